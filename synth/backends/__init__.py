"""Local solvers for the synthesis NLP. Each backend module has ``solve(ctx, x0, slots) -> ndarray``.

- ``ipopt``: IPOPT through CasADi, exact derivatives (default).
"""

BACKENDS = ("ipopt",)
