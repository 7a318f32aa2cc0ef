"""The model layer: the one-DOF contact loop of each scheme, its discretisation, and the arm's mass along the normal.

Along the contact normal the manipulator is a mass ``m`` [kg] on a flexible *base* whose compliance
``G_b`` is a sum of *modes* ``1/(m_i s^2 + b_i s + k_i)``; several *scenarios* (base parameter sets)
form the uncertainty set. A *scheme* is how the impedance controller acts: *position-based* (a servo
``G_s`` tracks a position the measured force shifts through the prefilter ``G_f``) or *force-based*
(the force is commanded directly); both put the filter ``Q`` in the force path, and both give the
contact admittance ``T = X/F_e`` [m/N] in one form, ``T = (1 + delta)/(m s^2 (c + delta))``
(docs/theory.md sections 1-2). The modules hold the plant (:mod:`.plant`), the design (:mod:`.design`),
the filter sections, the loop as expressions and polynomials, the law as it runs (:mod:`.law`), its
discretisation and the arm (:mod:`.arm`). Units SI, frequencies in rad/s.
"""
