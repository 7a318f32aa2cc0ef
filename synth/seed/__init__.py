"""The seed report's rig, experiments and figures, reproduced.

The *seed* is the research report this project implements, *Robust impedance control of flexible
structure mounted manipulators performing contact tasks*: chapter 3 the one-DOF robust schemes and
their example (figures 3.11-3.16), chapter 4 a two-link lab *rig* on a flexible base (figures
4.5-4.9). :mod:`.rig` holds the rig's numbers and the seed's hand design, :mod:`.figures` and
:mod:`.contact_runs` draw the figures, :mod:`.numbers` the values each claim rests on, and
:mod:`.reproduce` writes them all (``synth reproduce``). Units SI, frequencies in rad/s.

Terms: *scheme*: defined once in :mod:`synth`.
"""
