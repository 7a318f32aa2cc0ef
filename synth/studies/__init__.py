"""Many designs at once: the trade-off curve and sweeps over a grid of problem keys.

Each study runs the synthesis many times and tabulates what it found: :mod:`.tradeoff` the best
objective ``J`` against the stiffest *wall* (a spring [N/m] the sampled loop must stay stable against),
:mod:`.sweep` one synthesis per point of a grid of problem keys, :mod:`.stock_cost` what keeping the
stock ros2_control admittance_controller costs against the seed's law with its filter ``Q``, and
:mod:`.workspace` the seed's rig over its workspace of poses.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""
