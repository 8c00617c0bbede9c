"""Single-factor calibration curves: a polynomial fit of a sweep and its inverse (the
paper's Eq 8, 10, 11 from Tables 1-3, inverted at the bench measurement)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demcal.errors import DemcalError


class InverseError(DemcalError):
    """The measured response is outside what the curve covers, or not unique there."""


@dataclass(frozen=True)
class CalibrationCurve:
    """y = c[0] x^deg + ... + c[deg] (numpy's order) over the swept ``x_range``."""

    coefficients: np.ndarray
    x_range: tuple[float, float]
    r2: float
    r2_adj: float
    x: np.ndarray
    y: np.ndarray

    def __call__(self, x):
        return np.polyval(self.coefficients, x)

    def inverse(self, y_target: float, name: str = "response") -> float:
        """The x in the swept range where the curve equals ``y_target``."""
        lo, hi = self.x_range
        c = np.array(self.coefficients, dtype=float)
        c[-1] -= y_target
        roots = np.roots(c)
        real = roots[np.abs(roots.imag) <= 1e-9 * max(1.0, np.abs(roots).max())].real
        inside = np.unique(np.round(real[(real >= lo - 1e-12) & (real <= hi + 1e-12)], 12))
        span = self(np.linspace(lo, hi, 201))
        if inside.size == 0:
            raise InverseError(f"{name} = {y_target:g}: outside what the curve covers over "
                               f"{lo:g}..{hi:g} ({span.min():.4g} to {span.max():.4g}); "
                               "widen the sweep")
        if inside.size > 1:
            where = ", ".join(f"{v:.4g}" for v in inside)
            raise InverseError(f"{name} = {y_target:g}: reached at {where} in {lo:g}..{hi:g}: "
                               "the curve is not monotonic there")
        return float(inside[0])

    def equation(self, x: str = "x", digits: int = 6) -> str:
        deg = len(self.coefficients) - 1
        parts = []
        for i, c in enumerate(self.coefficients):
            power = deg - i
            term = f"{abs(c):.{digits}g}" + (f" {x}^{power}" if power > 1 else
                                              f" {x}" if power == 1 else "")
            parts.append(("-" if c < 0 else "") + term if i == 0 else
                         (" - " if c < 0 else " + ") + term)
        return "y = " + "".join(parts)


def fit_curve(x, y, degree: int = 2) -> CalibrationCurve:
    """Least-squares polynomial of ``degree`` through the sweep (x, y), with R^2 and
    adjusted R^2 (n - 1) / (n - p) scaling, p = degree + 1."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise DemcalError(f"calibration curve: x {x.shape} and y {y.shape} must be equal 1-D")
    if np.unique(x).size <= degree + 1:
        raise DemcalError(f"calibration curve: degree {degree} needs more than {degree + 1} "
                          f"distinct x values (have {np.unique(x).size})")
    coefs = np.polyfit(x, y, degree)
    resid = y - np.polyval(coefs, x)
    sst = float(((y - y.mean()) ** 2).sum())
    r2 = 1 - float(resid @ resid) / sst
    n, p = x.size, degree + 1
    r2_adj = 1 - (1 - r2) * (n - 1) / (n - p)
    return CalibrationCurve(coefs, (float(x.min()), float(x.max())), r2, r2_adj, x, y)
