"""A repose 'run' in no time for the bayes method's campaign tests: the angle a smooth
function of B1, B2, B3 plus a seed's scatter of 1 degree, flat (no flank in one direction)
where B3 < 0.04, with a pile height and a fill's bulk density; a discharge's rate that
falls with B2 and a grain-on-grain restitution of about B1 (``other_test``, each with a
seed's scatter). ``seeded_pile``: the same
mean with a part of the scatter that belongs to the seed (the same at every set a seed
runs), as a real pile's fill and lift are. ``python -m
tests.calibration.stand_in CONFIG OUT`` runs a serial campaign on it (slowed to 0.05 s a
run, so a test can kill it mid-method)."""

import sys
import time

import numpy as np

from demcal.calibration import executors as ex

FLAT_BELOW = 0.04


def angle(b1, b2, b3):
    return 14.0 + 4.0 * b1 + 10.0 * b2 + 60.0 * b3


def discharge_rate(b1, b2, b3):
    return 0.16 - 0.1 * (b2 - 0.3) - 0.01 * (b1 - 0.45)


def particle_restitution(b1, b2, b3):
    return 0.98 * b1 - 0.02 * b2


def other_test(task):
    """A discharge (scatter 0.002 kg/s) or collision (0.01) run."""
    p = task.params
    rng = np.random.default_rng(task.seed)
    b = (p["restitution"], p["static_friction"], p["rolling_friction"])
    if task.experiment == "discharge":
        return {"discharge_rate_kg_s": discharge_rate(*b) + rng.normal(0.0, 0.002),
                "bulk_density_kg_m3": 700.0}, 0.0, None, {}
    return {"restitution": particle_restitution(*b) + rng.normal(0.0, 0.01)}, 0.0, None, {}


def stand_in_pile(task, delay: float = 0.0):
    if task.experiment != "repose":
        return other_test(task)
    p = task.params
    rng = np.random.default_rng(task.seed)
    b1, b2, b3 = p["restitution"], p["static_friction"], p["rolling_friction"]
    a = angle(b1, b2, b3) + rng.normal(0.0, 1.0)
    flat = b3 < FLAT_BELOW
    by = {d: (0.0 if flat and d == "x" else a) for d in ("x", "y", "-x", "-y")}
    time.sleep(delay)
    return ({"repose_angle_deg": a, "repose_angle_azimuthal_deg": a,
             "repose_angle_by_direction_deg": by, "n_filled": 400,
             "pile_height_mm": 20.0 + 0.5 * a, "bulk_density_kg_m3":
             700.0 - 200.0 * b2 + rng.normal(0.0, 2.0)}, 0.0, None, {})


def seeded_pile(task, rho: float, sd: float):
    """A stand-in pile of scatter ``sd`` about ``angle``, a fraction ``rho`` of its variance
    the seed's own (correlation rho between two sets' piles on one seed)."""
    p = task.params
    b1, b2, b3 = p["restitution"], p["static_friction"], p["rolling_friction"]
    at = [round(v * 1e9) for v in (b1, b2, b3)]
    seed_part = np.random.default_rng([task.seed, 0x5EED]).normal()
    own = np.random.default_rng([task.seed, *at]).normal()
    a = angle(b1, b2, b3) + sd * (rho ** 0.5 * seed_part + (1 - rho) ** 0.5 * own)
    by = {d: a for d in ("x", "y", "-x", "-y")}
    return ({"repose_angle_deg": a, "repose_angle_azimuthal_deg": a,
             "repose_angle_by_direction_deg": by, "n_filled": 400,
             "pile_height_mm": 20.0 + 0.5 * a, "bulk_density_kg_m3": 700.0}, 0.0, None, {})


if __name__ == "__main__":
    from demcal.calibration import Campaign, load_campaign, make_executor

    ex.run_task = lambda task: stand_in_pile(task, 0.05)
    Campaign(load_campaign(sys.argv[1]), sys.argv[2], make_executor("serial")).run()
