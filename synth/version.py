"""The one version string of the package (pyproject.toml reads it: ``[tool.setuptools.dynamic]``).

``synth --version`` prints it, and a sweep's point digest includes it, so that a resumed sweep computes
again the points an earlier version computed.
"""

__version__ = "0.1.0"
