"""Time-domain contact experiments of a design: the continuous loop and the sampled loop as it runs.

The *contact test* is the seed's experiment (the seed: the research report this project implements):
the manipulator starts at rest pressed into a *wall* (a spring of stiffness [N/m], optionally with
damping, that pushes but never pulls) on its flexible base, the set-point steps further in, and the
filter ``Q`` may be switched on late. :mod:`.contact` is the entry, :mod:`.continuous` integrates the
continuous law with the plant, :mod:`.stepped` steps the sampled controller as the runtimes do, and
:mod:`.shared` holds the plant against the wall, the events and the output files. Times in s, forces
in N, positions in m.
"""
