"""The particle-wall stages: a sweep of the drop, slide or roll test, the quadratic curve
of its level means, its inverse at the bench target, and verification runs there with
their percent error. Each stage starts from the values the stages before it found."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from demcal.calibration.runner import CampaignError, Runner
from demcal.doe.designs import sweep
from demcal.errors import DemcalError
from demcal.experiments import ContactParameters
from demcal.rsm import fit_curve

log = logging.getLogger("demcal.calibration")

# per wall stage: experiment, parameter, the measured value key
WALL_STAGES = {
    "wall_restitution": ("drop", "wall_restitution", "rebound_height_mm"),
    "wall_static_friction": ("slide", "wall_static_friction", "slide_angle_deg"),
    "wall_rolling_friction": ("roll", "wall_rolling_friction", "roll_angle_deg"),
}


def wall_stage(runner: Runner, stage: str, target: float, params: ContactParameters
               ) -> tuple[float, dict[str, Any]]:
    """The value of ``stage``'s parameter that meets ``target``, and the stage's report."""
    experiment, name, key = WALL_STAGES[stage]
    wall = runner.config.wall
    sw = getattr(wall, name.removeprefix("wall_"))
    design = sweep(name, sw.start, sw.stop, sw.step)
    levels = design.actual[:, 0]
    tasks = [runner.task(stage, experiment, params.model_copy(update={name: float(v)}),
                         (i, r)) for i, v in enumerate(levels) for r in range(sw.replicates)]
    values = np.array([r[key] for r in runner.simulate(stage, tasks)]).reshape(
        len(levels), sw.replicates)
    means = values.mean(axis=1)
    curve = fit_curve(levels, means)
    try:
        found = curve.inverse(target, key)
    except DemcalError as err:
        raise CampaignError(f"{stage}: {err}") from None
    check = [runner.task(f"{stage}_verification", experiment,
                         params.model_copy(update={name: found}), ("verify", r))
             for r in range(wall.verification_replicates)]
    verified = [r[key] for r in runner.simulate(f"{stage}_verification", check)]
    error = 100 * abs(np.mean(verified) - target) / target
    runner.table(f"{stage}_sweep.csv", [name, *(f"{key}_{r + 1}" for r in
                                               range(sw.replicates)), f"{key}_mean"],
                 [[v, *row, m] for v, row, m in zip(levels, values, means, strict=True)])
    log.info("%s: %s = %.4f (curve %s, R2 adj %.5f), verified %s = %.4g (%.2f %%)",
             stage, name, found, curve.equation(name), curve.r2_adj, key,
             np.mean(verified), error)
    return found, {"value": found, "levels": levels.tolist(), "means": means.tolist(),
                   "replicates": values.tolist(), "response": key,
                   "curve": curve.coefficients.tolist(), "equation": curve.equation(name),
                   "r2": curve.r2,
                   "r2_adj": curve.r2_adj, "target": target, "verification": verified,
                   "verification_error_percent": error}
