"""A twin experiment on the real engine: does a particle stage on three bench tests pin the
parameters that the repose angle alone leaves free?

1. The bench: at a true set (``--truth`` B1 B2 B3, inside SN29's ranges) the engine runs
   ``--piles`` repose piles, ``--discharges`` discharges of a small flat silo (``--silo``,
   ``--orifice``, ``--fill`` mm) and ``--collisions`` pendulum collisions, each of 10
   impacts, on seeds no campaign draws. Their means, standard deviations and counts are
   the bench targets, as a user's repeats would be.
2. For each of ``--methods``: the particle stage calibrated as a user would, from the
   repose angle alone and from all three tests, on the same ``--budget`` (repose piles,
   the verification's included: default bayes 40 and replicated 64; with three tests each
   pile comes with one discharge and one collision), the wall stages skipped (their
   parameters the truth's: SN29's records).
3. One table: each campaign's simulations per test and its wall time, each parameter's 95 %
   interval among the sets consistent with the targets (``identifiability``) and whether
   it holds the truth, and the width of B1's and B2's intervals against the angle alone's.

Everything is kept in ``--out`` (the bench runs in a run store, each campaign in its own
folder): a rerun resumes. ``OUT/bench.toml`` is the bench record as a measurements file.

Usage: ``python benchmarks/twin.py [--truth 0.40 0.30 0.065] [--piles 40]
[--discharges 20] [--collisions 10] [--budget N] [--methods bayes replicated]
[--workers 2] [--out bench-twin]``
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from pile_store import piles

from calibration import campaign
from demcal.calibration import CampaignConfig
from demcal.experiments import EXPERIMENTS, ContactParameters

BENCH_ENTROPY = 0x7417  # the bench's seeds: a sequence no campaign draws from
TOLERANCE = {"discharge_rate_kg_s": 0.02, "particle_restitution": 0.02}  # of the target
BUDGET = {"bayes": 40, "replicated": 64}  # as --quick's bayes (32) and chain (64), bayes a
# little more: its Sobol start takes 15
KEYS = {"repose": "repose_angle_azimuthal_deg", "discharge": "discharge_rate_kg_s",
        "collision": "restitution"}


def bench(truth: ContactParameters, setup: dict, counts: dict[str, int], workers: int,
          out: Path) -> dict[str, dict]:
    """Each test's bench record at the truth: mean, std, n (and the values)."""
    record = {}
    for test_name, n in counts.items():
        test = EXPERIMENTS[test_name](setup.get(test_name, {}))
        seeds = [int(np.random.SeedSequence([BENCH_ENTROPY, j]).generate_state(1)[0])
                 for j in range(n)]
        t0 = time.perf_counter()
        got = [r for r, _ in piles(out / "bench", test, truth, seeds, workers,
                                   stage=f"bench_{test_name}")]
        values = np.array([r[KEYS[test_name]] for r in got])
        record[test_name] = {"mean": float(values.mean()), "std": float(values.std(ddof=1)),
                             "n": int(values.size), "values": values.tolist(),
                             "wall_s": time.perf_counter() - t0}
        print(f"bench {test_name}: {values.mean():.5g} ± {values.std(ddof=1):.3g} (sd) over "
              f"{values.size} runs; standard error {values.std(ddof=1) / math.sqrt(n):.3g}",
              flush=True)
    return record


def bench_file(record: dict, setup: dict, path: Path) -> None:
    """The twin's bench record as a user's measurements file: SN29's built-in sheet with
    the twin's repose angles, discharge rates (and its silo) and pendulum restitutions in
    place of its own (``examples/multi_test/bench.toml`` is one)."""
    import tomllib

    import tomli_w

    from demcal.materials.records import data_dir

    raw = tomllib.loads((data_dir() / "bench" / "soybean_sn29.toml").read_text())
    raw["repose"] = {"angle_deg": [round(v, 3) for v in record["repose"]["values"]]}
    raw["discharge"] = {"rate_g_s": [round(v * 1e3, 2) for v in record["discharge"]["values"]],
                        **setup["discharge"]}
    raw["collision"] = {"restitution": [round(v, 4) for v in record["collision"]["values"]]}
    raw["source"] = {"citation": "demcal, benchmarks/twin.py: a simulated bench (a twin "
                                 "experiment)",
                     "notes": "repose, discharge and collision simulated at B1 {restitution}, "
                              "B2 {static_friction}, B3 {rolling_friction}; the other tables "
                              "are SN29's (Chen et al. 2024)".format(**record["truth"])}
    path.write_text(tomli_w.dumps(raw))


def calibrated(method: str, tests: list[str], record: dict, setup: dict, budget: int,
               workers: int, folder: Path) -> tuple[dict, float]:
    """The particle stage from ``tests``' bench values: its results.json and wall time."""
    r = record["repose"]
    responses = [{"name": KEYS["repose"]}]
    for name in tests[1:]:
        b = record[name]
        response = "particle_restitution" if name == "collision" else KEYS[name]
        responses.append({"name": response, "target": b["mean"], "std": b["std"],
                          "n": b["n"], "tolerance": TOLERANCE[response] * b["mean"]})
    particle = {"method": method, "budget": budget, "verification_replicates": 5,
                "lift_speed_piles": 0,
                **({"responses": responses} if len(responses) > 1 else {}),
                **({"initial": 12} if method == "bayes" else
                   {"levels": 5, "ccd": "face", "center_points": 2, "replicates": 2})}
    config = CampaignConfig.model_validate({
        "skip": ["wall_restitution", "wall_static_friction", "wall_rolling_friction"],
        "targets": {"repose_angle_deg": r["mean"], "repose_angle_std_deg": r["std"],
                    "repose_angle_n": r["n"]},
        "particle": particle, "experiments": setup})
    return campaign(config, folder, workers)


def runs_by_test(folder: Path) -> dict[str, tuple[int, float]]:
    """The runs of a campaign's store per test: how many, and their summed wall time."""
    import sqlite3

    with sqlite3.connect(folder / "runs.sqlite") as db:
        rows = db.execute("SELECT experiment, count(*), sum(wall_time_s) FROM runs WHERE "
                          "status = 'succeeded' GROUP BY experiment").fetchall()
    return {e: (n, w) for e, n, w in rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--truth", type=float, nargs=3, default=[0.40, 0.30, 0.065])
    ap.add_argument("--piles", type=int, default=40)
    ap.add_argument("--discharges", type=int, default=20)
    ap.add_argument("--collisions", type=int, default=10)
    ap.add_argument("--silo", type=float, default=70.0)
    ap.add_argument("--orifice", type=float, default=35.0)
    ap.add_argument("--fill", type=float, default=80.0)
    ap.add_argument("--budget", type=int, default=None,
                    help="repose piles of each campaign (default: bayes 40, replicated 64)")
    ap.add_argument("--methods", nargs="+", default=["bayes", "replicated"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("bench-twin"))
    a = ap.parse_args()
    for name in ("piles", "discharges", "collisions"):
        if getattr(a, name) < 2:
            ap.error(f"--{name}: at least 2 (a bench target needs its scatter)")
    a.out.mkdir(parents=True, exist_ok=True)
    names = ("restitution", "static_friction", "rolling_friction")
    truth = ContactParameters(**dict(zip(names, a.truth, strict=True)))
    setup = {"discharge": {"silo_diameter_mm": a.silo, "orifice_diameter_mm": a.orifice,
                           "fill_height_mm": a.fill}}
    record = bench(truth, setup, {"repose": a.piles, "discharge": a.discharges,
                                  "collision": a.collisions}, a.workers, a.out)
    record["truth"] = dict(zip(names, a.truth, strict=True))
    (a.out / "bench.json").write_text(json.dumps(record, indent=1))
    bench_file(record, setup, a.out / "bench.toml")
    rows, widths = [], {}
    for method in a.methods:
        for tests in (["repose"], ["repose", "discharge", "collision"]):
            label = f"{method}_{'+'.join(tests)}"
            budget = a.budget or BUDGET[method]
            results, wall = calibrated(method, tests, record, setup, budget, a.workers,
                                       a.out / label)
            identified = results["stages"]["particle"]["identifiability"]["parameters"]
            counts = runs_by_test(a.out / label)
            cells = []
            for j, n in enumerate(names):
                lo, hi = identified[n]["interval95"]
                widths[(method, len(tests), n)] = hi - lo
                cells.append(f"{lo:.3f}-{hi:.3f} {'✓' if lo <= a.truth[j] <= hi else '✗'}")
            sims = ", ".join(f"{n} {t}" for t, (n, _) in counts.items())
            rows.append((method, " + ".join(tests), sims, wall / 60, *cells))
            print(f"{label}: {sims}; {wall / 60:.1f} min", flush=True)
    print(f"\ntruth B1 {a.truth[0]}, B2 {a.truth[1]}, B3 {a.truth[2]}; budgets (repose "
          f"piles) {', '.join(f'{m} {a.budget or BUDGET[m]}' for m in a.methods)}\n")
    print("| method | tests | simulations | wall min | B1 95 % | B2 95 % | B3 95 % |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for method, tests, sims, minutes, *cells in rows:
        print(f"| {method} | {tests} | {sims} | {minutes:.1f} | " + " | ".join(cells) + " |")
    print("\n| method | B1 width, three tests / angle alone | B2 width ratio |")
    print("| --- | --- | --- |")
    for method in a.methods:
        ratio = [widths[(method, 3, n)] / widths[(method, 1, n)] for n in names[:2]]
        print(f"| {method} | {ratio[0]:.2f} | {ratio[1]:.2f} |")


if __name__ == "__main__":
    main()
