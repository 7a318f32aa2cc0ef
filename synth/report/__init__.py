"""The per-design report: figures, certificates, the sampled loop and the contact test, as HTML and Markdown.

A *design* is the controller chosen for a problem (servo gains and filter ``Q``, or the stock controller's
parameters); its *certificate* is the exact check of the continuous loop (stability, crossings of the
negative real axis, the robust condition (3.55) of the seed, the research report this project
implements); the *sampled loop* is the controller as it runs at its sample time against a range of walls
(springs of stiffness [N/m]); the *contact test* is the seed's time-domain experiment against one wall.
:mod:`.document` writes the report, :mod:`.figures` draws its figures.

Terms:

- *(3.55)*: the seed's robust contact condition: with the base's phase unknown and only a bound on
  its magnitude trusted, no admissible base makes the Nyquist curve of ``T`` cross the negative real
  axis; its ratio (the base's magnitude bound over the largest the design tolerates, at each
  frequency) must stay below 1, and the synthesis aims at ``robustness.max_ratio`` (default 0.99);
- *stock*: ros2_control's ``admittance_controller`` as shipped (``law: admittance_controller``), as
  opposed to the seed's law with its filter ``Q`` (``law: seed``).
"""
