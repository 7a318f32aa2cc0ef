"""The problem layer: the validated, immutable problem read from YAML, the strict YAML reader and the bounds.

A *problem* is one YAML file: the manipulator, the desired impedance, the base's modes, the servo, the
filter's structure and bounds, the frequency grid, the objective and the criteria, and optionally the
sampled runtime and the contact experiment. :mod:`.spec` holds its schema (pydantic: unknown keys and
bad values refused with one line naming the key path), :mod:`.yaml_reader` the reader that gives every
value one meaning, :mod:`.limits` the bound on every size and magnitude, :mod:`.kinds` the choices as
enums and :mod:`.admittance` the stock controller's keys. Units SI, frequencies in rad/s.

Terms: *seed*, *stock*: defined once in :mod:`synth`.
"""
