"""The repose-angle estimator on synthetic piles as low as the calibration's: its bias and
scatter against the known angle (docs/validation.md).

Rough cones (``tests/experiments/test_angle.cone``: noise 0.1 d, 10 % missing) whose apex
stands 3, 3.5, 4 and 5 diameters above the plate, at 15, 22.5 and 30 degrees, ``--cones`` seeds
each; and terraced piles of 4 and 5 whole layers (``terraced``) over 24 alignments of the
steps with the bins (8 turns of the lattice, 3 apex heights). Prints one markdown table.

Usage: ``python benchmarks/angle_low_piles.py [--cones 48]``
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tests.experiments.test_angle import D, cone, terraced

from demcal.experiments import repose_angle
from demcal.experiments.angle import azimuthal_repose_angle


def row(kind, height, angle, piles):
    four = np.array([repose_angle(p, r).mean - angle for p, r in piles])
    every = np.array([azimuthal_repose_angle(p, r) - angle for p, r in piles])
    tops = np.mean([repose_angle(p, r).height / D for p, r in piles])
    print(f"| {kind} | {height} | {tops:.2f} | {angle:g} | {len(piles)} | "
          f"{four.mean():+.2f} ± {four.std(ddof=1) / math.sqrt(four.size):.2f} | "
          f"{four.std(ddof=1):.2f} | {every.mean():+.2f} ± "
          f"{every.std(ddof=1) / math.sqrt(every.size):.2f} | {every.std(ddof=1):.2f} |",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cones", type=int, default=48)
    a = ap.parse_args()
    if a.cones < 2:
        ap.error(f"--cones {a.cones}: at least 2 (a standard error needs them)")
    print("| pile | apex (d) | highest top (d) | angle ° | piles | 4-flank bias ° (± SE) | "
          "4-flank sd ° | all-azimuth bias ° (± SE) | all-azimuth sd ° |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for height in (3, 3.5, 4, 5):
        for angle in (15.0, 22.5, 30.0):
            base = height * D / math.tan(math.radians(angle))
            row("rough cone", height, angle,
                [cone(angle, base=base, seed=s) for s in range(a.cones)])
    for layers in (4, 5):
        for angle in (22.5, 30.0):
            piles = [terraced(angle, layers, apex, turn) for apex in (0.25, 0.5, 0.75)
                     for turn in np.linspace(0.0, math.pi / 2, 8, endpoint=False)]
            row(f"terraced, {layers} layers", f"{layers}.25-{layers}.75", angle, piles)


if __name__ == "__main__":
    main()
