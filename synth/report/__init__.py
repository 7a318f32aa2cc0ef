"""The per-design report: figures, certificates, the sampled loop and the contact test, as HTML and Markdown.

A *design* is the controller chosen for a problem (servo gains and filter ``Q``, or the stock controller's
parameters); its *certificate* is the exact check of the continuous loop (stability, crossings of the
negative real axis, the robust condition (3.55) of the seed, the research report this project
implements); the *sampled loop* is the controller as it runs at its sample time against a range of walls
(springs of stiffness [N/m]); the *contact test* is the seed's time-domain experiment against one wall.
:mod:`.document` writes the report, :mod:`.figures` draws its figures.

Terms: *(3.55)*, *stock*: defined once in :mod:`synth`.
"""
