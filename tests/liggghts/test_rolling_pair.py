"""Rolling resistance between two spheres on both engines: a head-on impact of two SN29
spheres spinning as if rolling on each other (tests/physics/test_pair_rolling.py), equal
and unequal radii, under ``cdt_relative`` (LIGGGHTS' ``cdt``) and ``epsd`` (LIGGGHTS'
``epsd``), with rolling friction 0.1 and no sliding friction, so that the rolling torque
alone turns them. The spins after the impact must agree."""

from __future__ import annotations

import numpy as np
import pytest

from demcal.liggghts.deck import Deck
from tests.physics.test_pair_rolling import RADII, spinning_impact

# Of each sphere's spin change. cdt: demcal is within 1e-6 of the closed form (tests/physics) and
# the engines differ by up to 1.3e-5 (LIGGGHTS' own step): 1e-4. epsd: the spring and its
# dashpot act on each engine's own spin estimate (demcal's end-of-step one, LIGGGHTS'
# half-step one), as the tangential dashpot in tests/liggghts/test_oblique.py; they
# differ by up to 2.8e-4: 2e-3. A rolling radius R_i for R* turns the unequal pair 2.7
# times as much, a torque on one sphere only leaves the other unturned.
TOLERANCE = {"cdt_relative": 1e-4, "epsd": 2e-3}


@pytest.mark.parametrize("radii", RADII, ids=list(RADII))
@pytest.mark.parametrize("law", list(TOLERANCE))
def test_a_spinning_pair_impact_turns_alike_on_both_engines(liggghts, law, radii):
    ri, rj = RADII[radii]
    sim, steps = spinning_impact(ri, rj, law)
    w0 = sim.state.angular_velocity[:, 2].copy()
    twin, _ = spinning_impact(ri, rj, law)  # its state, untouched, for LIGGGHTS
    deck = Deck(twin.model, twin.state, [], (0.0, 0.0, 0.0), dt=sim.dt,
                bounds=((-4 * ri, -2 * ri, -2 * ri), (4 * ri, 2 * ri, 2 * ri)))
    sim.run(steps)
    assert sim.contacts() == 0
    deck.run(steps)
    deck.write_final()
    final = deck.execute().final()
    lg = np.column_stack([final[f"omega{c}"] for c in "xyz"])
    own = sim.state.angular_velocity
    change = np.abs(own[:, 2] - w0)
    assert np.all(change > 0.05 * np.abs(w0))  # the rolling torque did turn them
    assert np.all(np.abs(own[:, 2] - lg[:, 2]) < TOLERANCE[law] * change), (own, lg)
    assert np.abs(lg[:, :2]).max() < 1e-9 * np.abs(w0).max()
