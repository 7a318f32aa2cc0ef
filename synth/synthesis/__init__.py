"""The synthesis layer: the NLP over alpha and the filter sections, its search and exchange loops, and the backends.

The synthesis chooses the *design*, the servo scale alpha and the time constants [s] of the filter
``Q``'s sections, that minimises the objective ``J`` (the deviation of the contact admittance ``T``
from the desired ``G_d``) subject to the *criterion* (the robust condition (3.55), or no crossing of
the negative real axis when the base's phase is known) and, when the problem requires walls, the
sampled loop's stability. Terms used across the modules:

- *NLP*: the nonlinear program a *backend* (local solver: IPOPT, SciPy, CVXPY) solves, compiled once
  per problem structure (:mod:`.layout` its variables, in log coordinates);
- *slot*: one row of the compiled NLP that imposes the criterion at one frequency [rad/s] (or the
  sampled loop at one wall [N/m]) passed in as a parameter; unused slots are left open;
- *exchange*: solve, check the design exactly, put the frequencies and walls where the check fails
  into slots, solve again (:mod:`.exchange`);
- *certificate*: the exact check of the continuous loop (:func:`synth.criteria.certify.certify`, no
  grid); the sampled loop's *judge* is its eigenvalue check (:func:`synth.criteria.sampled_loop.check_sampled`).
  These two decide a design's status, never the optimiser's rows;
- *search*: the quasi-random scan and the starts it gives (:mod:`.search`); *continuation*: the
  required wall raised in stages (:mod:`.continuation`).

Frequencies in rad/s, walls in N/m, time constants in s.

Terms: *seed*, *(3.55)*: defined once in :mod:`synth`.
"""
