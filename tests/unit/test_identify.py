"""What the bench tests pin, on surfaces whose answer is known: an angle that depends on B3
alone pins B3 to the band its target allows and leaves B1 and B2 free; an angle along
B2 + B3 makes the two trade off."""

import numpy as np
import pytest
from scipy import stats

from demcal.calibration.particle.identify import consistent_sets, identifiability
from demcal.doe.designs import Factor, central_composite
from demcal.rsm import fit_response_surface
from demcal.rsm.refine import Target

FACTORS = [Factor("restitution", 0.15, 0.75), Factor("static_friction", 0.2, 0.5),
           Factor("rolling_friction", 0.02, 0.2)]
CHOSEN = {"restitution": 0.45, "static_friction": 0.35, "rolling_friction": 0.11}


def test_an_angle_of_b3_alone_pins_b3_to_its_band_and_leaves_b1_b2_free():
    """Angle = 20 + 5 x3 (coded), exact; a target of 22.5 with a standard error of 0.1 on
    4 df: the consistent points have |5 x3 - 2.5| <= t(4) 0.1, x3 in 0.5 -+ 0.0555."""
    ccd = central_composite(FACTORS, "face", 2)
    surface = fit_response_surface(ccd, 20.0 + 5.0 * ccd.coded[:, 2])
    target = Target(22.5, 0.1, 4.0)
    draws = consistent_sets([surface], FACTORS, [target], [(-1.0, 1.0)] * 3, seed=0)
    band = stats.t.ppf(0.975, 4.0) * 0.1 / 5.0
    b3 = FACTORS[2]
    assert draws[:, 2].min() >= b3.decode(0.5 - band) - 1e-9
    assert draws[:, 2].max() <= b3.decode(0.5 + band) + 1e-9
    out = identifiability(FACTORS, draws, CHOSEN, "test", "the test's choice")
    p = out["parameters"]
    assert p["rolling_friction"]["verdict"] == "pinned"
    assert p["rolling_friction"]["share_of_range"] == pytest.approx(0.95 * band, rel=0.05)
    assert p["restitution"]["verdict"] == p["static_friction"]["verdict"] == "free"
    assert out["sentences"][0].startswith("B1 is not determined by these tests")
    assert "0.45 is the test's choice" in out["sentences"][0]
    assert abs(out["correlations"]["restitution"]["rolling_friction"]) < 0.1


def test_an_angle_along_b2_plus_b3_makes_them_trade_off():
    ccd = central_composite(FACTORS, "face", 2)
    surface = fit_response_surface(ccd, 20.0 + 4.0 * (ccd.coded[:, 1] + ccd.coded[:, 2]))
    draws = consistent_sets([surface], FACTORS, [Target(20.0, 0.2, 4.0)], [(-1.0, 1.0)] * 3,
                            seed=1)
    out = identifiability(FACTORS, draws, CHOSEN, "test", "the test's choice")
    assert out["correlations"]["static_friction"]["rolling_friction"] < -0.9
    assert any(s.startswith("B2 and B3 trade off") for s in out["sentences"])


def test_a_second_response_on_b1_pins_b1_as_well():
    """The angle of the first test (its target to 0.5 on 4 df: B3's band 0.5 -+ 0.28
    coded) and a restitution 0.5 + 0.2 x1 with its target 0.54 to 0.02 on 9 df: the sets
    consistent with both lie in both bands, so B1's share of its range is the band's,
    2 t(9) 0.02 / 0.2 of the coded width 2, times the 95 % of the draws the central
    interval holds; B2 stays free (about 130 draws: its share is 0.95 to about 0.02)."""
    ccd = central_composite(FACTORS, "face", 2)
    angle = fit_response_surface(ccd, 20.0 + 5.0 * ccd.coded[:, 2])
    bounce = fit_response_surface(ccd, 0.5 + 0.2 * ccd.coded[:, 0])
    draws = consistent_sets([angle, bounce], FACTORS, [Target(22.5, 0.5, 4.0),
                                                      Target(0.54, 0.02, 9.0)],
                            [(-1.0, 1.0)] * 3, seed=0)
    band1 = stats.t.ppf(0.975, 9.0) * 0.02 / 0.2
    assert np.all(np.abs(FACTORS[0].code(draws[:, 0]) - 0.2) <= band1 + 1e-9)
    out = identifiability(FACTORS, draws, CHOSEN, "test", "the test's choice")["parameters"]
    assert out["restitution"]["share_of_range"] == pytest.approx(0.95 * band1, rel=0.1)
    assert out["restitution"]["verdict"] == out["rolling_friction"]["verdict"] == "pinned"
    assert out["static_friction"]["verdict"] == "free"


def test_too_few_consistent_sets_say_so():
    out = identifiability(FACTORS, np.zeros((3, 3)), CHOSEN, "test", "the test's choice")
    assert out["parameters"] == {} and "cannot be told" in out["sentences"][0]
