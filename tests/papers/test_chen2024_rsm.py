"""The paper's statistics from its own data: Tables 6 -> 7 and Eq 13, Tables 1-3 -> Eq 8,
10, 11 and their inverses, Table 4 -> the CCD's levels, and the optimum of Eq 14."""

import numpy as np
import pytest

from demcal.doe import Design, Factor, steepest_ascent, sweep
from demcal.rsm import Goal, climb_levels, fit_curve, fit_response_surface, optimise

TABLE6 = [  # B1, B2, B3, repose angle: factorial, axial (as printed), six centre points
    (0.25, 0.25, 0.05, 19.03), (0.45, 0.25, 0.05, 18.54), (0.25, 0.35, 0.05, 21.52),
    (0.45, 0.35, 0.05, 21.09), (0.25, 0.25, 0.11, 25.78), (0.45, 0.25, 0.11, 24.77),
    (0.25, 0.35, 0.11, 26.98), (0.45, 0.35, 0.11, 25.05), (0.18, 0.30, 0.08, 22.68),
    (0.52, 0.30, 0.08, 21.32), (0.35, 0.22, 0.08, 24.13), (0.35, 0.38, 0.08, 25.15),
    (0.35, 0.30, 0.03, 17.95), (0.35, 0.30, 0.13, 26.75), (0.35, 0.30, 0.08, 22.45),
    (0.35, 0.30, 0.08, 23.18), (0.35, 0.30, 0.08, 22.97), (0.35, 0.30, 0.08, 22.40),
    (0.35, 0.30, 0.08, 23.64), (0.35, 0.30, 0.08, 23.34)]
FACTORS = (Factor("B1", 0.25, 0.45), Factor("B2", 0.25, 0.35), Factor("B3", 0.05, 0.11))


@pytest.fixture(scope="module")
def surface():
    a = np.array(TABLE6)
    # the axial points coded by their actual distance from the centre (0.18 -> -1.7 ...)
    coded = np.column_stack([f.code(a[:, j]) for j, f in enumerate(FACTORS)])
    return fit_response_surface(Design("table6", FACTORS, coded), a[:, 3])


def _as_printed(value, printed, digits):
    """Whether ``value`` prints as ``printed`` to ``digits`` decimals: within half a unit of
    the last digit, a tie included. (B1*B2's sum of squares is exactly the tie 0.09245,
    printed 0.0924; the fit gives it to within an ulp either side depending on the machine's
    BLAS, so ``round`` went one way on one machine and the other on the next.)"""
    return abs(value - printed) <= 0.5 * 10.0 ** -digits * (1 + 1e-9)


def test_table7_anova_to_its_printed_precision(surface):
    t = surface.anova
    printed = {  # source: (SS, df, MS, F, p) as Table 7 prints them
        "Model": (119.56, 9, 13.28, 56.32, None), "B1": (2.76, 1, 2.76, 11.72, 0.0065),
        "B2": (5.07, 1, 5.07, 21.47, 0.0009), "B3": (101.36, 1, 101.36, 429.67, None),
        "B1*B2": (0.0924, 1, 0.0924, 0.3919, 0.5453), "B1*B3": (0.5100, 1, 0.5100, 2.16, 0.1722),
        "B2*B3": (1.58, 1, 1.58, 6.72, 0.0269), "B1^2": (2.26, 1, 2.26, 9.56, 0.0114),
        "B2^2": (4.27, 1, 4.27, 18.08, 0.0017), "B3^2": (1.10, 1, 1.10, 4.65, 0.0565),
        "Residual": (2.36, 10, 0.2359, None, None),
        "Lack of Fit": (1.14, 5, 0.2276, 0.9321, 0.5298),
        "Pure Error": (1.22, 5, 0.2442, None, None), "Cor Total": (121.92, 19, None, None, None),
    }
    for source, (ss, df, ms, f, p) in printed.items():
        row = t.row(source)
        digits = max(len(str(ss).split(".")[1]), 2)
        assert _as_printed(row.sum_sq, ss, digits), source
        assert row.df == df, source
        if ms is not None:
            assert _as_printed(row.mean_sq, ms, len(str(ms).split(".")[1])), source
        if f is not None:
            assert _as_printed(row.F, f, len(str(f).split(".")[1])), source
        if p is not None:
            assert _as_printed(row.p, p, 4), source
    assert t.row("Model").p < 1e-4 and t.row("B3").p < 1e-4
    assert [r.mark for r in t.rows[:10]] == ["**", "**", "**", "**", "", "", "*", "*", "**", ""]
    assert round(t.fit["r2"], 4) == 0.9807 and round(t.fit["r2_adj"], 4) == 0.9632
    # the paper's "standard deviation 2.12 %" is the coefficient of variation
    assert round(t.fit["cv_percent"], 2) == 2.12


def test_eq13_coefficients_except_the_misprinted_b3_squared(surface):
    c = surface.coefficients_coded()
    eq13 = {"Intercept": 23.01, "B1": -0.4479, "B2": 0.6213, "B3": 2.73, "B1*B2": -0.1075,
            "B1*B3": -0.2525, "B2*B3": -0.4450, "B1^2": -0.3880, "B2^2": 0.5875}
    for term, value in eq13.items():
        digits = len(str(value).split(".")[1])
        assert round(c[term], digits) == pytest.approx(value), term
    # Eq 13 prints -0.2973 B3^2; the data give -0.2793 (two digits swapped)
    assert round(c["B3^2"], 4) == -0.2793


def test_the_actual_unit_equation_predicts_what_the_coded_one_does(surface):
    actual = np.array([[0.30, 0.27, 0.07], [0.52, 0.38, 0.13]])
    coded = np.column_stack([f.code(actual[:, j]) for j, f in enumerate(FACTORS)])
    ca = surface.coefficients_actual()
    x1, x2, x3 = actual.T
    by_hand = (ca["Intercept"] + ca["B1"] * x1 + ca["B2"] * x2 + ca["B3"] * x3
               + ca["B1*B2"] * x1 * x2 + ca["B1*B3"] * x1 * x3 + ca["B2*B3"] * x2 * x3
               + ca["B1^2"] * x1**2 + ca["B2^2"] * x2**2 + ca["B3^2"] * x3**2)
    assert np.allclose(by_hand, surface.predict(coded), rtol=1e-12)


def test_optimum_nearest_the_centre_is_the_papers(surface):
    """Eq 14: 22.5 deg inside the axial bounds; the paper reports B1 0.35, B2 0.30, B3 0.074."""
    bounds = [(float(f.code(lo)), float(f.code(hi)))
              for f, (lo, hi) in zip(FACTORS, [(0.18, 0.52), (0.22, 0.38), (0.03, 0.13)],
                                     strict=True)]
    best = optimise([surface], [Goal("target", 17.95, 26.98, target=22.5)], bounds, seed=1)[0]
    assert best.responses[0] == pytest.approx(22.5, abs=1e-6)
    assert best.actual["B1"] == pytest.approx(0.35, abs=0.005)
    assert best.actual["B2"] == pytest.approx(0.30, abs=0.005)
    assert best.actual["B3"] == pytest.approx(0.074, abs=0.001)


def test_table4_climb_gives_the_ccd_levels():
    path = steepest_ascent([("B1", 0.15, 0.75), ("B2", 0.20, 0.50), ("B3", 0.02, 0.20)], 7)
    best, levels = climb_levels(path, [9.25, 19.03, 23.10, 25.59, 31.74, 35.40, 36.66], 22.5)
    assert best == 2
    for f, (lo, hi) in zip(levels, [(0.25, 0.45), (0.25, 0.35), (0.05, 0.11)], strict=True):
        assert (f.low, f.high) == pytest.approx((lo, hi))


@pytest.mark.parametrize(("grid", "response", "eq", "r2_adj", "measured", "inverse"), [
    ((0.40, 0.60, 0.05), [46.04, 55.63, 66.76, 79.56, 95.04],
     (384.28571, -140.42571, 40.826), 0.99981, 59.93, 0.4710),
    ((0.35, 0.60, 0.05), [20.22, 22.80, 24.90, 26.16, 29.28, 31.40],
     (12.71429, 31.69286, 7.77786), 0.98647, 26.397, 0.4908),
    ((0.02, 0.07, 0.01), [1.38, 2.28, 2.46, 3.12, 3.66, 4.26],
     (-10.71429, 55.82143, 0.37286), 0.97259, 2.375, 0.0361),
])
def test_tables_1_to_3_give_eq_8_10_11(grid, response, eq, r2_adj, measured, inverse):
    x = sweep("x", *grid).actual[:, 0]
    curve = fit_curve(x, response)
    assert np.allclose(curve.coefficients, eq, rtol=0, atol=5e-5 * np.abs(eq).max())
    # the paper prints the adjusted R^2 and calls it R^2
    assert round(curve.r2_adj, 5) == r2_adj and curve.r2 > curve.r2_adj
    # paper: 0.474 (Eq 8), 0.474 / 0.493 (Eq 10, abstract 0.496), 0.0361 (Eq 11)
    assert curve.inverse(measured) == pytest.approx(inverse, abs=1e-4)
