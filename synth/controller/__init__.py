"""The controller file: the one reader and the one writer of controller.json, and the bounds on what is read."""
