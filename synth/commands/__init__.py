"""One module per ``synth`` sub-command; each has ``add_arguments(parser)`` and ``run(args) -> int``."""
