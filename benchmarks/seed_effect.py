"""How much of a pile's angle belongs to its seed? Piles on the same seeds at three sets near
the SN29 solution: the seed correlation rho between sets (a part of the angle that moves
with the seed, not with the parameters), with its 95 % interval (Fisher z); and, on every
pile, the 4-flank angle beside the angle over all azimuths (the same mean? a lower scatter
between seeds?).

With rho > 0, piles that share seeds across a design shift the fitted level together: over
k distinct seeds the level carries a shift of sd sigma sqrt(rho / k) that pure error does
not see (docs/physics.md). Prints two markdown tables. The piles are kept in ``--store``
(a run store), so a stopped run resumes.

Usage: ``python benchmarks/seed_effect.py [--piles 48] [--workers 2] [--store DIR]``
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from pile_store import piles
from scipy import stats

from demcal.experiments import ContactParameters, CylinderLiftReposeTest
from demcal.experiments.angle import azimuthal_repose_angle

SETS = {  # the paper's set, a set beside it in B3 only, and one across the CCD's region
    "A (0.35, 0.30, 0.074)": ContactParameters(),
    "B (0.35, 0.30, 0.080)": ContactParameters(rolling_friction=0.080),
    "C (0.40, 0.33, 0.068)": ContactParameters(restitution=0.40, static_friction=0.33,
                                               rolling_friction=0.068),
}


def fisher_ci(r: float, n: int) -> tuple[float, float]:
    z, h = math.atanh(r), 1.96 / math.sqrt(n - 3)
    return math.tanh(z - h), math.tanh(z + h)


def sd_ci(v: np.ndarray) -> tuple[float, float, float]:
    """The sample sd and its 95 % chi-square interval."""
    n, s = v.size, float(v.std(ddof=1))
    return s, s * math.sqrt((n - 1) / stats.chi2.ppf(0.975, n - 1)), \
        s * math.sqrt((n - 1) / stats.chi2.ppf(0.025, n - 1))


def seed_correlation(y: np.ndarray) -> tuple[float, float, float, float]:
    """The intraclass correlation of piles on one seed across sets, from the two-way
    ANOVA of ``y`` (seeds x sets, no replicate): (MS_seed - MS_res) / (MS_seed + (k - 1)
    MS_res), its 95 % interval from the F distribution, and the seed effect's p."""
    n, k = y.shape
    grand = y.mean()
    ms_seed = k * np.sum((y.mean(axis=1) - grand) ** 2) / (n - 1)
    res = y - y.mean(axis=1, keepdims=True) - y.mean(axis=0, keepdims=True) + grand
    df = (n - 1) * (k - 1)
    f = ms_seed / (np.sum(res ** 2) / df)

    def icc(v):
        return float((v - 1) / (v + k - 1))

    return (icc(f), icc(f / stats.f.ppf(0.975, n - 1, df)), icc(f / stats.f.ppf(0.025, n - 1, df)),
            float(stats.f.sf(f, n - 1, df)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--piles", type=int, default=48)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--store", default="bench-out/seed_effect")
    a = ap.parse_args()
    seeds = [int(s) for s in np.random.SeedSequence(2024).generate_state(a.piles)]
    test = CylinderLiftReposeTest()
    runs = {name: piles(a.store, test, p, seeds, a.workers) for name, p in SETS.items()}
    four = {n: np.array([r["repose_angle_deg"] for r, _ in v]) for n, v in runs.items()}
    every = {n: np.array([azimuthal_repose_angle(z["position"], z["radius"]) for _, z in v])
             for n, v in runs.items()}
    names = list(SETS)
    print("| sets (B1, B2, B3) | pairs | sd ° | rho (95 %) | shift sd at k = 2 seeds ° |")
    print("| --- | --- | --- | --- | --- |")
    for i, j in ((0, 1), (0, 2), (1, 2)):
        x, y = four[names[i]], four[names[j]]
        r = float(np.corrcoef(x, y)[0, 1])
        lo, hi = fisher_ci(r, x.size)
        sd = math.sqrt(0.5 * (x.var(ddof=1) + y.var(ddof=1)))
        print(f"| {names[i][:1]}, {names[j][:1]} | {x.size} | {sd:.2f} | {r:.2f} "
              f"({lo:.2f} to {hi:.2f}) | {sd * math.sqrt(max(r, 0) / 2):.2f} |")
    rho, lo, hi, p = seed_correlation(np.column_stack([four[n] for n in names]))
    print(f"\nall three sets: seed correlation (intraclass, seed x set ANOVA) {rho:.2f} "
          f"(95 % {lo:.2f} to {hi:.2f}), seed effect p = {p:.2f}")
    print()
    print("| set | piles | 4-flank mean ° | all-azimuth mean ° | paired difference ° (95 %) "
          "| 4-flank sd ° (95 %) | all-azimuth sd ° (95 %) | Pitman-Morgan p |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in [*names, "all, each set's mean removed"]:
        if name in four:
            x, y = four[name], every[name]
        else:
            x = np.concatenate([four[n] - four[n].mean() for n in names])
            y = np.concatenate([every[n] - every[n].mean() for n in names])
        d = y - x
        h = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
        sx, sy = sd_ci(x), sd_ci(y)
        # Pitman-Morgan: equal variances of paired values <=> sum and difference uncorrelated
        p = stats.pearsonr(x + y, x - y).pvalue
        print(f"| {name} | {x.size} | {x.mean():.2f} | {y.mean():.2f} | {d.mean():+.2f} "
              f"({d.mean() - h:+.2f} to {d.mean() + h:+.2f}) | {sx[0]:.2f} ({sx[1]:.2f}-"
              f"{sx[2]:.2f}) | {sy[0]:.2f} ({sy[1]:.2f}-{sy[2]:.2f}) | {p:.2g} |")
    print()
    print(f"{3 * a.piles} piles in {a.store}")


if __name__ == "__main__":
    main()
