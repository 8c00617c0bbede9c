"""Does the calibrated set land on its target, within the interval it states? Each
campaign's set verified on fresh piles.

For each campaign seed and each of ``--methods`` (default: replicated, bayes): the
campaign (default or ``--quick``), then its calibrated set verified on ``--fresh`` fresh
piles (seeds no campaign draws; default 100, 40 with ``--quick``; the paper's single-run
method on ``--paper-piles``). A set holds when |verified mean - 22.5| <= sqrt(stated^2 +
verification^2), the stated 95 % half-width of the simulated mean at the set and the
fresh piles' own 95 % half-width. The methods after the first reuse its wall stages from
its store (the same runs). Prints one markdown table with each method's particle-stage
simulations and wall time beside the information bound 1.96 sigma / sqrt(n) at them;
every pile is kept in OUT/verification.json, rewritten after each batch, and each campaign
in its own folder (a rerun reuses the stored runs).

Usage: ``python benchmarks/calibration.py [--quick] [--seeds 0 1] [--fresh N]
[--paper-piles 24] [--workers 2] [--methods replicated bayes paper] [--budget N]
[--out bench-calibration]``
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import shutil
import time
from pathlib import Path

import numpy as np
from scipy import stats

from demcal.calibration import Campaign, CampaignConfig, make_executor
from demcal.calibration.executors import Task
from demcal.experiments import EXPERIMENTS, ContactParameters

TARGET = 22.5
VERIFY_ENTROPY = 0x5EED  # fresh piles: a seed sequence no campaign draws from


def campaign(config: CampaignConfig, out: Path, workers: int) -> tuple[dict, float]:
    """The campaign's results.json as a dict, and its wall time."""
    pool = make_executor("processes", workers)
    t0 = time.perf_counter()
    try:
        results = Campaign(config, out, pool).run()
    finally:
        pool.close()
    return results.model_dump(mode="json"), time.perf_counter() - t0


def fresh_piles(results: dict, config: CampaignConfig, seed: int, max_piles: int,
                batch: int, workers: int, log: dict, key: str) -> dict:
    """``max_piles`` piles at the calibrated set, on seeds no campaign draws."""
    params = ContactParameters(**{**{f"wall_{k}": v for k, v in
                                     results["particle_wall"].items()},
                                  **results["particle_particle"]})
    test = EXPERIMENTS["repose"](config.experiment_config("repose"))
    params = test.parameters(params)
    angles: list[float] = log.setdefault(key, [])
    angle = (results.get("verification") or {}).get("angle", "repose_angle_deg")
    pool = make_executor("processes", workers)
    try:
        while len(angles) < max_piles:
            todo = range(len(angles), min(len(angles) + batch, max_piles))
            seeds = [int(np.random.SeedSequence([VERIFY_ENTROPY, seed, j]).generate_state(1)[0])
                     for j in todo]
            tasks = [Task("fresh", "repose", test.config.model_dump(), params.model_dump(), s,
                          test.digest(params, s)) for s in seeds]
            got = {t.seed: r for t, (r, _, err, _) in pool.map(tasks) if err is None}
            angles += [got[s][angle] for s in seeds if s in got]
            Path(log["_path"]).write_text(json.dumps({k: v for k, v in log.items()
                                                      if k != "_path"}, indent=1))
    finally:
        pool.close()
    a = np.asarray(angles)
    h = _half(angles)
    return {"n": a.size, "mean": float(a.mean()), "std": float(a.std(ddof=1)), "half": h}


def _particle_minutes(out: Path, results: dict) -> float:
    """The particle stage's wall time: from its first run's start to its last run's end, as
    the run store records them (``updated``: when a run was stored), over this method's
    stages and its verification runs (a store may hold another method's runs too)."""
    import sqlite3

    method = results["stages"]["particle"]["method"]
    stages = {"bayes": {"particle_bayes"}}.get(
        method, {"particle_ascent", "particle_ccd", "particle_refinement"})
    verification = set(results["verification"]["digests"])
    with sqlite3.connect(out / "runs.sqlite") as db:
        rows = db.execute("SELECT digest, stage, updated - wall_time_s, updated FROM runs "
                          "WHERE status = 'succeeded'").fetchall()
    spans = [(a, b) for d, stage, a, b in rows if stage in stages or d in verification]
    return (max(b for _, b in spans) - min(a for a, _ in spans)) / 60 if spans else 0.0


def _half(angles) -> float:
    a = np.asarray(angles)
    return float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--fresh", type=int, default=None,
                    help="fresh piles per set (default 100; 40 with --quick)")
    ap.add_argument("--paper-piles", type=int, default=24)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--methods", nargs="+", default=["replicated", "bayes"])
    ap.add_argument("--budget", type=int, default=None,
                    help="the particle stage's budget of every method (default: each one's)")
    ap.add_argument("--out", type=Path, default=Path("bench-calibration"))
    a = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    a.out.mkdir(parents=True, exist_ok=True)
    path = a.out / "verification.json"
    log = json.loads(path.read_text()) if path.exists() else {}
    log["_path"] = str(path)
    rows = []
    for seed in a.seeds:
        for method in a.methods:
            particle = {"method": method, **({"budget": a.budget} if a.budget else {})}
            base = CampaignConfig.model_validate({"seed": seed, "particle": particle})
            config = base.quick() if a.quick else base
            preset = "quick" if a.quick else "default"
            out = a.out / f"{preset}_{method}{a.budget or ''}_seed{seed}"
            first = a.out / f"{preset}_{a.methods[0]}{a.budget or ''}_seed{seed}" / "runs.sqlite"
            if method != a.methods[0] and first.exists() and not out.exists():
                # the wall stages are the same runs: reuse them from the first method's store
                out.mkdir(parents=True)
                shutil.copy(first, out / "runs.sqlite")
            results, wall = campaign(config, out, a.workers)
            particle = results["stages"]["particle"]
            single = method == "paper"
            fresh = fresh_piles(results, config, seed, a.paper_piles if single else
                                a.fresh or (40 if a.quick else 100), 10 * a.workers,
                                a.workers, log, out.name)
            stop = (particle.get("bayes") or particle.get("refinement") or {}).get("stopped",
                                                                                 "-")
            u = particle["uncertainty"]
            stated = u["ci95_deg"][1] - u["predicted_deg"]
            holds = abs(fresh["mean"] - TARGET) <= math.hypot(stated, fresh["half"])
            bound = u.get("information_bound_deg")
            lift = particle.get("lift_speed") or {"speeds": []}
            rows.append([out.name, f"{wall / 60:.1f}", f"{_particle_minutes(out, results):.1f}",
                         particle["simulations"], stop,
                         f"{u['predicted_deg']:.2f} ± {stated:.2f}",
                         "-" if bound is None else f"{bound:.2f}",
                         " / ".join(f"{results['particle_particle'][k]:.4g}" for k in
                                    ("restitution", "static_friction", "rolling_friction")),
                         f"{fresh['mean']:.2f} ± {fresh['half']:.2f} (n={fresh['n']})",
                         f"{fresh['mean'] - TARGET:+.2f}",
                         f"{math.hypot(stated, fresh['half']):.2f}",
                         "yes" if holds else "**no**",
                         " / ".join(f"{sh['rolling_friction']:.4g}" for sh in lift["speeds"])
                         or "-"])
            print("|", " | ".join(map(str, rows[-1])), "|", flush=True)
    print()
    print("| campaign | wall min | particle stage min | particle sims | stop | stated at the set "
          "(95 %) ° | information bound ° | B1 / B2 / B3 | fresh piles: mean ± 95 % ° | "
          "off 22.5 ° | bound √(stated² + verification²) ° | holds | B3 at half / double "
          "the lift speed |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print("|", " | ".join(map(str, r)), "|")


if __name__ == "__main__":
    main()
