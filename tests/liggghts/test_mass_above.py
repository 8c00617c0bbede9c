"""The discharge test's one new quantity, the mass above a plane, on both engines against
free fall: spheres released at rest from known heights, too far apart to touch, cross the
plane z = 0 at t_i = sqrt(2 z_i / g); every recorded row holds the mass of the spheres not
yet across, counted by hand (rows within one step of a crossing left out, where the two
engines' step ends may fall either side)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from demcal.engine import Simulation
from demcal.engine.state import ParticleState
from demcal.engine.triggers import MassAbove
from demcal.experiments import ContactParameters, DropTest
from demcal.liggghts.deck import Deck

G = 9.81
HEIGHTS = np.array([0.004, 0.011, 0.019, 0.027, 0.036])  # m above the plane at release
RADIUS, DENSITY = 0.00355, 1252.0


def _state() -> ParticleState:
    x = 0.02 * np.arange(len(HEIGHTS))  # 20 mm apart: never in contact
    return ParticleState.spheres(np.column_stack([x, np.zeros_like(x), HEIGHTS]), RADIUS,
                                 DENSITY)


def _expected(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mass above z = 0 at times t, and the rows far enough from any crossing."""
    mass = DENSITY * 4.0 / 3.0 * math.pi * RADIUS**3
    cross = np.sqrt(2.0 * HEIGHTS / G)
    above = (cross[None, :] > t[:, None]).sum(axis=1) * mass
    return above, np.abs(t[:, None] - cross[None, :]).min(axis=1) > 2e-5


@pytest.mark.parametrize("engine", ["builtin", "liggghts"])
def test_the_mass_above_a_plane_follows_free_fall(engine, request):
    if engine == "liggghts":
        request.getfixturevalue("liggghts")
    test = DropTest(engine=engine)
    model = test.model(ContactParameters())
    bounds = ((-0.02, -0.02, -0.05), (0.1, 0.02, 0.05))
    run = (Simulation(model, _state(), [], gravity=(0.0, 0.0, -G), bounds=bounds)
           if engine == "builtin" else Deck(model, _state(), [], (0.0, 0.0, -G),
                                            bounds=bounds))
    run.record("held", (MassAbove(0.0),), 50)
    run.run(int(0.1 / run.dt))
    rows = run.finish().series["held"]
    t = (rows[:, 0] - rows[0, 0]) * run.dt
    expected, clear = _expected(t)
    assert clear.sum() > 100
    assert np.allclose(rows[clear, 1], expected[clear], rtol=1e-6, atol=0.0)
    assert expected[0] > 0 and expected[-1] == 0.0  # from all above to none
