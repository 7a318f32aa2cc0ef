"""The problem layer: the validated, immutable problem read from YAML (spec), the strict YAML reader and the bounds
on every size and magnitude."""
