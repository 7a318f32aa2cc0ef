"""Many designs at once: the trade-off curve and sweeps over a grid of problem keys."""
