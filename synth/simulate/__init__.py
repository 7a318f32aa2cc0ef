"""Time-domain contact experiments of a design: the continuous loop and the sampled loop as it runs."""
