"""A complex number carried as a (real, imaginary) pair.

CasADi has no complex type, so the contact model is written once over this
pair type; the same equations then run on NumPy arrays (verification, plots)
and on CasADi expressions (the optimiser). Frequencies are in rad/s.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Cplx", "jw"]


class Cplx:
    """Complex value ``re + j im`` whose parts are NumPy arrays, floats or CasADi expressions."""

    __slots__ = ("re", "im")
    __array_ufunc__ = None  # make NumPy arrays defer to Cplx's reflected operators

    def __init__(self, re, im=0.0):
        self.re = re
        self.im = im

    @staticmethod
    def lift(value) -> "Cplx":
        """Return ``value`` as a ``Cplx`` (real scalars and arrays get a zero imaginary part)."""
        if isinstance(value, Cplx):
            return value
        if isinstance(value, complex):
            return Cplx(value.real, value.imag)
        return Cplx(value, 0.0)

    def __add__(self, other):
        o = Cplx.lift(other)
        return Cplx(self.re + o.re, self.im + o.im)

    __radd__ = __add__

    def __neg__(self):
        return Cplx(-self.re, -self.im)

    def __sub__(self, other):
        o = Cplx.lift(other)
        return Cplx(self.re - o.re, self.im - o.im)

    def __rsub__(self, other):
        return Cplx.lift(other) - self

    def __mul__(self, other):
        o = Cplx.lift(other)
        return Cplx(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re)

    __rmul__ = __mul__

    def __truediv__(self, other):
        o = Cplx.lift(other)
        den = o.re * o.re + o.im * o.im
        return Cplx(
            (self.re * o.re + self.im * o.im) / den,
            (self.im * o.re - self.re * o.im) / den,
        )

    def __rtruediv__(self, other):
        return Cplx.lift(other) / self

    def conj(self) -> "Cplx":
        """Complex conjugate."""
        return Cplx(self.re, -self.im)

    def abs2(self):
        """Squared magnitude ``re**2 + im**2``."""
        return self.re * self.re + self.im * self.im

    def to_complex(self):
        """NumPy complex array (only for NumPy-valued parts)."""
        return np.asarray(self.re) + 1j * np.asarray(self.im)


def jw(w) -> Cplx:
    """The Laplace variable on the imaginary axis, ``s = j w``, with ``w`` in rad/s."""
    return Cplx(0.0 * w, w)
