"""The criteria layer: what a design must meet, the certificate that proves it, the limits no filter can beat.

Each criterion is one class in one module behind :class:`~synth.criteria.criterion.Criterion`
(stability, no crossing, (3.55), realisable blocks, passivity, the sampled loop, the data check);
:func:`~synth.criteria.registry.required_criteria` decides which a problem requires.
"""
