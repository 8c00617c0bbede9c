"""The bayes method's settings on a noisy stand-in for the simulated repose angle: how far
the chosen set's true mean lands from the target, and whether its stated interval covers
that, over many calibrations.

The stand-in is a smooth quadratic over the three coded parameters with the target
contour through the box, plus Gaussian scatter of 2.7 degrees (what one pile scatters by);
each calibration draws its own scatter. For each row (the length scale's lower bound, the
chosen point's share of the batch criterion): ``--reps`` calibrations of ``--budget`` runs
from a Sobol start of 16, batches of 2. Prints one markdown table.

Usage: ``python benchmarks/bayes_standin.py [--reps 24] [--budget 65]
[--rows 0.05:0.5 0.5:0.5 0.5:0.8 0.5:0.95 1.0:0.95]``
"""

from __future__ import annotations

import argparse
import os
import time
from multiprocessing import Pool

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one process per core, no oversubscription

TARGET, SCATTER = 22.5, 2.7


def stand_in(x):
    x1, x2, x3 = x.T
    return 24 + 1.5 * x1 + 4 * x2 + 6 * x3 - 1.5 * x3 ** 2 + 0.8 * x2 * x3


def one(args):
    length, weight, rep, budget = args
    import demcal.bayes.sequential as seq
    import demcal.bayes.surrogate as sur
    from demcal.bayes import Response, calibrate
    from demcal.rsm.refine import Target

    sur.LENGTH_BOUNDS = (length, 50.0)
    seq.CHOSEN_WEIGHT = weight
    rng = np.random.default_rng([rep, 0x57])

    def simulate(points):
        return ((stand_in(points) + rng.normal(0, SCATTER, len(points)))[:, None],
                np.ones(len(points), bool))

    r = calibrate([Response("angle", Target(TARGET), 0.5)], 3, simulate, initial=16, batch=2,
                  budget=budget, seed=rep)
    return (float(stand_in(r.chosen[None])[0] - TARGET), float(r.half_width[0]),
            float(np.sqrt(r.surrogates[0].noise_var)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=24)
    ap.add_argument("--budget", type=int, default=65)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rows", nargs="+",
                    default=["0.05:0.5", "0.5:0.5", "0.5:0.8", "0.5:0.95", "1.0:0.95"])
    a = ap.parse_args()
    print(f"| length scale lower bound (coded) | chosen point's share | runs | rms error of "
          f"the chosen set's mean ° | mean 95 % half-width ° | covered (of {a.reps}) | "
          "fitted scatter ° (true 2.7) | s |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    with Pool(a.workers) as pool:
        for row in a.rows:
            length, weight = map(float, row.split(":"))
            t0 = time.perf_counter()
            out = np.array(pool.map(one, [(length, weight, rep, a.budget)
                                          for rep in range(a.reps)]))
            err, half, noise = out.T
            print(f"| {length:g} | {weight:g} | {a.budget} | {np.sqrt(np.mean(err ** 2)):.2f} | "
                  f"{half.mean():.2f} | {int(np.sum(np.abs(err) <= half))} | "
                  f"{noise.mean():.2f} | {time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
