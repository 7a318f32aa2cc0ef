"""The synthesis layer: the NLP over α and the filter sections, its search and exchange loops, and the local solvers
(backends)."""
