"""The repose angle at the paper's set against the cylinder's lift speed, down to where it
stops changing: does a quasi-static limit exist? Every speed on the same seeds, so the
step from one speed to the next is a paired difference (its 95 % t interval). Prints one
markdown table; the piles are kept in ``--store`` (a run store), so a stopped run resumes.

Usage: ``python benchmarks/lift_speed.py [--piles 10] [--speeds 0.02 0.01 0.005 0.0025
0.00125] [--workers 2] [--store DIR]``
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from pile_store import piles
from scipy import stats

from demcal.experiments import ContactParameters, CylinderLiftReposeTest
from demcal.experiments.angle import azimuthal_repose_angle


def t_interval(v: np.ndarray) -> tuple[float, float]:
    h = stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size)
    return float(v.mean() - h), float(v.mean() + h)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--piles", type=int, default=10)
    ap.add_argument("--speeds", type=float, nargs="+",
                    default=[0.02, 0.01, 0.005, 0.0025, 0.00125])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--store", default="bench-out/lift_speed")
    a = ap.parse_args()
    seeds = [int(s) for s in np.random.SeedSequence(7).generate_state(a.piles)]
    print("| lift speed m/s | piles | 4-flank angle ° (95 %) | sd ° | all-azimuth angle ° "
          "(95 %) | step from the faster speed ° (95 %, paired) | wall s per pile |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    before = None
    for v in sorted(a.speeds, reverse=True):
        runs = piles(a.store, CylinderLiftReposeTest(lift_speed_m_s=v), ContactParameters(),
                     seeds, a.workers)
        four = np.array([r["repose_angle_deg"] for r, _ in runs])
        every = np.array([azimuthal_repose_angle(z["position"], z["radius"]) for _, z in runs])
        wall = np.mean([r["wall_time_s"] for r, _ in runs])
        step = "" if before is None else "{:+.2f} ({:+.2f} to {:+.2f})".format(
            (every - before).mean(), *t_interval(every - before))
        print(f"| {v:g} | {four.size} | {four.mean():.2f} ({t_interval(four)[0]:.2f}-"
              f"{t_interval(four)[1]:.2f}) | {four.std(ddof=1):.2f} | {every.mean():.2f} "
              f"({t_interval(every)[0]:.2f}-{t_interval(every)[1]:.2f}) | {step} | "
              f"{wall:.0f} |", flush=True)
        before = every


if __name__ == "__main__":
    main()
