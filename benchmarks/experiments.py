"""The virtual bench tests beside the paper's tables (docs/validation.md).

Prints, as markdown tables: Table 1 (drop: rebound height against e), Table 2 (slide angle
against A2), Table 3 (roll angle against A3), each with the paper's values and the
analytic e^2 H or atan(mu); the repose angle at the paper's final parameters (replicates),
against the lift speed and against the rolling law; and Table 4 (the steepest-ascent path).
Usage: ``python benchmarks/experiments.py [--part tables|repose|lift|rolling|ascent|all]
[--replicates 3]``; ``--part`` may be given several times.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from demcal.experiments import (
    ContactParameters,
    CylinderLiftReposeTest,
    DropTest,
    InclineRollTest,
    InclineSlideTest,
    PileNotSettledError,
    replicate_seeds,
)

TABLE1 = {0.40: 46.04, 0.45: 55.63, 0.50: 66.76, 0.55: 79.56, 0.60: 95.04}
TABLE2 = {0.35: 20.22, 0.40: 22.80, 0.45: 24.90, 0.50: 26.16, 0.55: 29.28, 0.60: 31.40}
TABLE3 = {0.02: 1.38, 0.03: 2.28, 0.04: 2.46, 0.05: 3.12, 0.06: 3.66, 0.07: 4.26}
TABLE4 = [  # B1, B2, B3, paper's repose angle
    (0.15, 0.20, 0.02, 9.25), (0.25, 0.25, 0.05, 19.03), (0.35, 0.30, 0.08, 23.10),
    (0.45, 0.35, 0.11, 25.59), (0.55, 0.40, 0.14, 31.74), (0.65, 0.45, 0.17, 35.40),
    (0.75, 0.50, 0.20, 36.66)]
BASE = ContactParameters()


def tables() -> None:
    print("| e | h_max paper (mm) | e² H (mm) | demcal h (mm) | demcal e from velocities |")
    print("| --- | --- | --- | --- | --- |")
    for e, paper in TABLE1.items():
        r = DropTest().run(BASE.model_copy(update={"wall_restitution": e}))
        print(f"| {e:.2f} | {paper:.2f} | {e * e * 250:.2f} | {r.values['rebound_height_mm']:.2f}"
              f" | {r.values['restitution']:.4f} |")
    for test, field, key, paper, label, what in (
            (InclineSlideTest(), "wall_static_friction", "slide_angle_deg", TABLE2, "A2",
             "slide angle"),
            (InclineRollTest(), "wall_rolling_friction", "roll_angle_deg", TABLE3, "A3",
             "roll angle")):
        print(f"\n| {label} | {what} paper (°) | atan {label} (°) | demcal (°) |")
        print("| --- | --- | --- | --- |")
        for mu, angle in paper.items():
            r = test.run(BASE.model_copy(update={field: mu}))
            print(f"| {mu:.2f} | {angle:.2f} | {math.degrees(math.atan(mu)):.2f} | "
                  f"{r.values[key]:.2f} |")


def _repose_row(label: str, params: ContactParameters, replicates: int, **config) -> list:
    test = CylinderLiftReposeTest(**config)
    angles, parts, n, wall = [], [], [], []
    for seed in replicate_seeds(0, replicates):
        t0 = time.perf_counter()
        try:
            r = test.run(params, seed)
        except PileNotSettledError as err:
            print(f"| {label} | not settled: {err} |")
            return []
        wall.append(time.perf_counter() - t0)
        angles.append(r.values["repose_angle_deg"])
        parts.append(r.values["repose_angle_by_direction_deg"])
        n.append(r.values["n_filled"])
    spread = np.std(angles, ddof=1) if len(angles) > 1 else 0.0
    dirs = "; ".join(", ".join(f"{v:.1f}" for v in p.values()) for p in parts)
    print(f"| {label} | {np.mean(angles):.2f} ± {spread:.2f} | {dirs} | "
          f"{int(np.mean(n))} | {np.mean(wall):.0f} |", flush=True)
    return angles


def _repose_header(first: str) -> None:
    print(f"\n| {first} | repose angle (°), mean ± std of replicates | by direction x, y, -x, "
          "-y per replicate | beans filled | wall s per run |")
    print("| --- | --- | --- | --- | --- |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", action="append",
                        choices=["tables", "repose", "lift", "rolling", "ascent", "all"])
    parser.add_argument("--replicates", type=int, default=3)
    args = parser.parse_args()
    parts = set(args.part or ["all"])
    every = "all" in parts
    k = args.replicates
    if every or "tables" in parts:
        tables()
    if every or "repose" in parts:
        _repose_header("parameters")
        _repose_row("paper's final (B1 0.35, B2 0.30, B3 0.074), defaults", BASE, k)
    if every or "lift" in parts:
        _repose_header("lift speed (m/s)")
        for v in (0.005, 0.01, 0.02, 0.05, 0.1):
            _repose_row(f"{v}", BASE, k, lift_speed_m_s=v)
    if every or "rolling" in parts:
        _repose_header("rolling law")
        for law in ("standard", "cdt_relative", "epsd"):
            _repose_row(law, BASE, k, rolling_model=law)
    if every or "ascent" in parts:
        _repose_header("Table 4: B1, B2, B3 (paper's angle)")
        for b1, b2, b3, paper in TABLE4:
            _repose_row(f"{b1}, {b2}, {b3} ({paper})", BASE.model_copy(
                update={"restitution": b1, "static_friction": b2, "rolling_friction": b3}), k)


if __name__ == "__main__":
    main()
