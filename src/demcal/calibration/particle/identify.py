"""Which parameters the bench tests pin and which they leave free.

From sets of (B1, B2, B3) consistent with the targets, each parameter gets its central 95 %
range, the share of its prior range that covers, their correlations and one sentence.
The consistent sets are the bayes method's posterior draws, or for the chain the points of
its design region where the fitted quadratic of every response meets its target within the
95 % interval of fit and target. For one response that is the set the chain's B3 interval
is cut from, with every parameter free instead of two held. Thresholds: a parameter whose
range covers at most half of its prior range is pinned, 90 % or more is free, anything
between is weakly pinned; a correlation of 0.7 or more in size is a trade-off along the
tests' ridge.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import qmc

from demcal.doe.designs import Factor

PINNED, FREE = 0.5, 0.9  # shares of the prior range
RIDGE = 0.7  # |correlation| that makes two parameters trade off
SYMBOL = {"restitution": "B1", "static_friction": "B2", "rolling_friction": "B3"}


def identifiability(factors: list[Factor], draws: np.ndarray, chosen: dict[str, float],
                    source: str, rule: str) -> dict[str, Any]:
    """The report of ``draws`` (n, k) actual parameter sets consistent with the targets,
    against each factor's range; ``chosen``: the calibrated set; ``source``: where the
    draws come from; ``rule``: how the set was chosen among them, for the sentences."""
    draws = np.atleast_2d(np.asarray(draws, dtype=float))
    if len(draws) < 10:
        return {"source": source, "draws": len(draws), "parameters": {},
                "correlations": {}, "sentences": [
                    f"Fewer than 10 parameter sets ({len(draws)}) meet the targets in the "
                    "design region: what the tests pin cannot be told from them."]}
    lo, hi = np.percentile(draws, [2.5, 97.5], axis=0)
    corr = np.corrcoef(draws.T)
    names = [f.name for f in factors]
    out: dict[str, Any] = {"source": source, "draws": len(draws), "parameters": {},
                           "correlations": {a: {b: float(corr[i, j]) for j, b in
                                                enumerate(names) if j != i}
                                            for i, a in enumerate(names)},
                           "sentences": []}
    for j, f in enumerate(factors):
        share = float((hi[j] - lo[j]) / (f.high - f.low))
        verdict = "pinned" if share <= PINNED else "free" if share >= FREE else "weakly pinned"
        sym = SYMBOL.get(f.name, f.name)
        span = f"{lo[j]:.3g}-{hi[j]:.3g}, {share:.0%} of its range {f.low:.3g}-{f.high:.3g}"
        sentence = {
            "pinned": f"{sym} is pinned by these tests: the sets that meet them lie in "
                      f"{span}.",
            "weakly pinned": f"{sym} is only weakly pinned by these tests: the sets that "
                             f"meet them lie in {span}.",
            "free": f"{sym} is not determined by these tests: the sets that meet them span "
                    f"{span}; its value {chosen[f.name]:.3g} is {rule}.",
        }[verdict]
        out["parameters"][f.name] = {"range": [f.low, f.high],
                                     "interval95": [float(lo[j]), float(hi[j])],
                                     "share_of_range": share, "verdict": verdict,
                                     "value": float(chosen[f.name])}
        out["sentences"].append(sentence)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(corr[i, j]) >= RIDGE:
                a, b = SYMBOL.get(names[i], names[i]), SYMBOL.get(names[j], names[j])
                out["sentences"].append(
                    f"{a} and {b} trade off along the tests' ridge (correlation "
                    f"{corr[i, j]:+.2f}): a bench test sensitive to one and not the other "
                    "would separate them.")
    return out


def consistent_sets(surfaces, factors: list[Factor], targets, bounds, seed: int,
                    points: int = 8192) -> np.ndarray:
    """The chain's consistent sets: scrambled Sobol points of the coded region ``bounds``
    where, for every response's surface and its target, |predicted mean - target| <=
    t sqrt(se_fit^2 + se_target^2) at 95 % (``surface.mean_interval`` gives the fit's
    part), in actual units."""
    from demcal.rsm.refine import combined_half_width

    k = len(factors)
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    coded = qmc.scale(qmc.Sobol(k, seed=seed).random(points), lo, hi)
    keep = np.ones(points, dtype=bool)
    for surface, target in zip(surfaces, targets, strict=True):
        iv = surface.mean_interval(coded)
        half = np.asarray(combined_half_width(iv.standard_error, iv.df, target), dtype=float)
        keep &= np.abs(np.asarray(iv.mean) - target.value) <= half
    return np.column_stack([f.decode(coded[keep, j]) for j, f in enumerate(factors)])
