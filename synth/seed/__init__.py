"""The seed report's rig, experiments and figures, reproduced."""
