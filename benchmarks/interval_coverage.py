"""Does the stated 95 % interval at the calibrated set hold its true mean 95 times in 100?
Whole particle stages (``Campaign``, the real code) on a stand-in pile that has what real
piles have, repeated over campaign seeds.

The stand-in's angle at (B1, B2, B3) is a smooth saturating function shaped on the paper's
Table 4 path (not a quadratic), plus a part that belongs to the seed (sd
sqrt(rho) sigma, the same at every set that runs that seed) and a part of its own
(sd sqrt(1 - rho) sigma); sigma grows with B3 (2.0 degrees at the cliff, 2.4 at the
solution, 3.4 at the top); below 11 degrees the pile runs out into a layer (no flank in
one direction, left out of the fit), a cliff on the low-friction side. The target is 22.5
degrees, exact; the true mean at the calibrated set is the function itself.

For each method and preset: ``--reps`` campaigns (seeds 0..reps-1), each counted covered
when the true mean lies in its stated interval; prints one markdown table with the
coverage and its 95 % Clopper-Pearson interval, the mean half-width, the information
bound 1.96 sigma / sqrt(n) at the stage's piles, and the rms error of the set's true mean.

Usage: ``python benchmarks/interval_coverage.py [--reps 200] [--rho 0.2] [--workers 2]
[--rows replicated:default replicated:quick bayes:default bayes:quick]
[--log FILE]``: each campaign's outcome is appended to ``--log`` (by default the tracked
``benchmarks/results/coverage.jsonl``), and a rerun continues where it stopped.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from multiprocessing import Pool
from pathlib import Path

import numpy as np
from scipy import stats

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one process per core

TARGET = 22.5
FLAT_BELOW_DEG = 11.0
RHO = 0.2  # the upper end of the measured seed correlation, 0.03 (-0.12 to 0.22)


def true_angle(b1, b2, b3):
    """The stand-in's mean angle (degrees): 8.3, 17.7, 23.1, 28.1, 31.3 and 33.8 along the
    paper's Table 4 path (paper: 9.25, 19.0, 23.1, 25.6, 31.7, 35.4)."""
    return (5.0 + 25.0 * (1.0 - np.exp(-(np.asarray(b3) - 0.01) / 0.05)) * (0.7 + b2)
            + 4.0 * (b1 - 0.35))


def scatter(b3):
    """The sd of one pile about the mean (degrees): 2.4 at the solution, as the
    all-azimuth angle scatters there (docs/physics.md)."""
    return 1.8 + 8.0 * np.asarray(b3)


def stand_in(rho: float):
    """A ``run_task`` replacement: the stand-in pile of a task."""
    from demcal.calibration.executors import Task  # noqa: F401 (the signature's type)

    def run(task):
        p = task.params
        b1, b2, b3 = p["restitution"], p["static_friction"], p["rolling_friction"]
        own = np.random.default_rng([task.seed, *(round(v * 1e9) for v in (b1, b2, b3))]
                                    ).normal()
        seed_part = np.random.default_rng([task.seed, 0x5EED]).normal()
        sd = scatter(b3)
        mean = float(true_angle(b1, b2, b3))
        a = mean + sd * (math.sqrt(rho) * seed_part + math.sqrt(1 - rho) * own)
        flat = mean < FLAT_BELOW_DEG
        by = {d: (0.0 if flat and d == "x" else a) for d in ("x", "y", "-x", "-y")}
        return ({"repose_angle_deg": a, "repose_angle_azimuthal_deg": a,
                 "repose_angle_by_direction_deg": by,
                 "n_filled": 400, "pile_height_mm": 20.0 + 0.5 * a,
                 "bulk_density_kg_m3": 700.0}, 0.0, None, {})

    return run


def one(args) -> tuple:
    method, preset, seed, rho = args
    import logging

    from demcal.calibration import Campaign, CampaignConfig, make_executor
    from demcal.calibration import executors as ex

    logging.disable(logging.WARNING)
    ex.run_task = stand_in(rho)
    Campaign._warm_up = lambda self: None  # the stand-in runs no engine
    config = CampaignConfig.model_validate({
        "seed": seed, "skip": ["wall_restitution", "wall_static_friction",
                               "wall_rolling_friction"],
        "targets": {"repose_angle_deg": TARGET},
        "particle": {"method": method, **({"batch": 2} if method == "bayes" else {})}})
    if preset == "quick":
        config = config.quick()
    with tempfile.TemporaryDirectory() as out:
        r = Campaign(config, out, make_executor("serial")).run()
    p = r.stages.particle
    lo, hi = p.uncertainty.ci95_deg
    pp = r.particle_particle
    true = float(true_angle(pp.restitution, pp.static_friction, pp.rolling_friction))
    standing = sum(1 for run in p.runs if not run.collapsed)
    return (bool(lo <= true <= hi), 0.5 * (hi - lo), true - TARGET, p.simulations, standing,
            float(scatter(pp.rolling_friction)))


def clopper_pearson(k: int, n: int) -> tuple[float, float]:
    lo = 0.0 if k == 0 else stats.beta.ppf(0.025, k, n - k + 1)
    hi = 1.0 if k == n else stats.beta.ppf(0.975, k + 1, n - k)
    return lo, hi


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=200)
    ap.add_argument("--rho", type=float, default=RHO)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--log", type=Path,
                    default=Path(__file__).parent / "results" / "coverage.jsonl",
                    help="each campaign's outcome, one line each: a rerun continues")
    ap.add_argument("--rows", nargs="+", default=["replicated:default", "replicated:quick",
                                                  "bayes:default", "bayes:quick"])
    a = ap.parse_args()
    print(f"stand-in: seed correlation {a.rho}, target {TARGET} deg exact\n")
    print("| method | preset | campaigns | covered | coverage (95 %) | mean half-width ° | "
          "bound 1.96 σ/√n ° | rms error of the set's true mean ° | simulations | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    done = {}  # (method, preset, seed, rho) -> outcome, from earlier runs of this script
    if a.log.exists():
        for line in a.log.read_text().splitlines():
            key, value = json.loads(line)
            done[tuple(key)] = value
    with Pool(a.workers) as pool, open(a.log, "a") as log:
        for row in a.rows:
            method, preset = row.split(":")
            t0 = time.perf_counter()
            todo = [(method, preset, s, a.rho) for s in range(a.reps)
                    if (method, preset, s, a.rho) not in done]
            for key, value in zip(todo, pool.imap(one, todo), strict=True):
                done[key] = value
                log.write(json.dumps([key, value]) + "\n")
                log.flush()
            out = [done[(method, preset, s, a.rho)] for s in range(a.reps)]
            covered = sum(o[0] for o in out)
            half = np.mean([o[1] for o in out])
            err = np.array([o[2] for o in out])
            bound = np.mean([1.96 * o[5] / math.sqrt(o[4]) for o in out])
            lo, hi = clopper_pearson(covered, a.reps)
            print(f"| {method} | {preset} | {a.reps} | {covered} | {covered / a.reps:.3f} "
                  f"({lo:.3f}-{hi:.3f}) | {half:.2f} | {bound:.2f} | "
                  f"{np.sqrt(np.mean(err ** 2)):.2f} | {np.mean([o[3] for o in out]):.0f} | "
                  f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
