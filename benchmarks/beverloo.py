"""The discharge test against Beverloo's law, W = C rho_b sqrt(g) (D0 - k d)^(5/2).

A flat-bottomed silo of SN29 beans discharges through ``--orifices`` (mm) at two
particle-particle static frictions (``--frictions``, B2), ``--runs`` fills each. Beverloo's
C and k are fitted to every run's rate and bulk density by least squares, with 95 %
intervals (t on n - 2 degrees of freedom), beside the published values: C 0.55-0.65 over
Beverloo et al.'s (1961) seeds and sands, and Nedderman et al.'s (1982) recommended
C = 0.58, k = 1.5. ``--liggghts`` also runs the middle orifice on LIGGGHTS and prints the
two engines' mean rates, their difference and its 95 % (Welch) interval.

The runs are kept in ``--store`` (a run store): a stopped benchmark resumes.

Usage: ``python benchmarks/beverloo.py [--orifices 32 38 44 48] [--frictions 0.3 0.6]
[--runs 2] [--silo 120] [--fill 150] [--liggghts] [--workers 2] [--store DIR]``
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from pile_store import piles
from scipy import optimize, stats

from demcal.experiments import ContactParameters, DischargeTest

G = 9.81


def beverloo(x, c, k):
    """W [kg/s] of (rho_b, D0, d) columns, Beverloo's law."""
    rho, d0, d = x
    return c * rho * math.sqrt(G) * np.clip(d0 - k * d, 0.0, None) ** 2.5


def fit(rho, d0, d, w):
    """C and k with their 95 % half-widths."""
    x = np.vstack([rho, d0, d])
    (c, k), cov = optimize.curve_fit(beverloo, x, w, p0=(0.58, 1.5))
    half = stats.t.ppf(0.975, len(w) - 2) * np.sqrt(np.diag(cov))
    return c, k, half


def runs(test, params, count, workers, store, label):
    seeds = list(range(count))
    return [r for r, _ in piles(Path(store) / label, test, params, seeds, workers,
                                stage=label)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--orifices", type=float, nargs="+", default=[32.0, 38.0, 44.0, 48.0])
    ap.add_argument("--frictions", type=float, nargs="+", default=[0.3, 0.6])
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--silo", type=float, default=120.0)
    ap.add_argument("--fill", type=float, default=150.0)
    ap.add_argument("--liggghts", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--store", type=Path, default=Path("bench-beverloo"))
    a = ap.parse_args()
    if len(a.orifices) < 3:
        ap.error("--orifices: at least 3 sizes to fit C and k with an interval")
    base = {"silo_diameter_mm": a.silo, "fill_height_mm": a.fill}
    d = DischargeTest(**base, orifice_diameter_mm=a.orifices[0]).particle.particle.diameter
    print(f"flat silo {a.silo:g} mm, bed {a.fill:g} mm, SN29 beans d = {d * 1e3:.2f} mm, "
          f"{a.runs} fills per point\n")
    print("| B2 | D0 mm | D0/d | runs | bulk kg/m³ | W g/s (95 %) | wall s per run |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    fits = []
    for mu in a.frictions:
        params = ContactParameters(static_friction=mu)
        rho, d0, w = [], [], []
        for size in a.orifices:
            test = DischargeTest(**base, orifice_diameter_mm=size)
            got = runs(test, params, a.runs, a.workers, a.store, f"mu{mu:g}_d{size:g}")
            rates = np.array([r["discharge_rate_kg_s"] for r in got])
            half = (stats.t.ppf(0.975, rates.size - 1) * rates.std(ddof=1) /
                    math.sqrt(rates.size)) if rates.size > 1 else math.nan
            bulk = np.array([r["bulk_density_kg_m3"] for r in got])
            wall = np.mean([r["wall_time_s"] for r in got])
            print(f"| {mu:g} | {size:g} | {size * 1e-3 / d:.2f} | {rates.size} | "
                  f"{bulk.mean():.0f} | {rates.mean() * 1e3:.1f} ± {half * 1e3:.1f} | "
                  f"{wall:.0f} |")
            rho += bulk.tolist()
            d0 += [size * 1e-3] * rates.size
            w += rates.tolist()
        fits.append((mu, *fit(np.array(rho), np.array(d0), np.full(len(w), d), np.array(w))))
    print("\n| B2 | C (95 %) | k (95 %) | published |")
    print("| --- | --- | --- | --- |")
    for mu, c, k, half in fits:
        print(f"| {mu:g} | {c:.3f} ± {half[0]:.3f} | {k:.2f} ± {half[1]:.2f} | C 0.55-0.65 "
              "(Beverloo et al. 1961); C 0.58, k 1.5 (Nedderman et al. 1982) |")
    if a.liggghts:
        size = a.orifices[len(a.orifices) // 2]
        params = ContactParameters(static_friction=a.frictions[0])
        rates = {}
        for name in ("builtin", "liggghts"):
            test = DischargeTest(**base, orifice_diameter_mm=size, engine=name)
            got = runs(test, params, a.runs, a.workers, a.store,
                       f"mu{a.frictions[0]:g}_d{size:g}" + ("" if name == "builtin" else
                                                            "_liggghts"))
            rates[name] = np.array([r["discharge_rate_kg_s"] for r in got])
        b, lg = rates["builtin"], rates["liggghts"]
        diff = b.mean() - lg.mean()
        se = math.sqrt(b.var(ddof=1) / b.size + lg.var(ddof=1) / lg.size)
        df = se**4 / ((b.var(ddof=1) / b.size) ** 2 / (b.size - 1)
                      + (lg.var(ddof=1) / lg.size) ** 2 / (lg.size - 1))
        h = stats.t.ppf(0.975, df) * se
        print(f"\nD0 {size:g} mm, B2 {a.frictions[0]:g}: demcal {b.mean() * 1e3:.1f} g/s, "
              f"LIGGGHTS {lg.mean() * 1e3:.1f} g/s ({b.size} runs each); difference "
              f"{diff * 1e3:+.1f} g/s, 95 % {(diff - h) * 1e3:+.1f} to {(diff + h) * 1e3:+.1f}")


if __name__ == "__main__":
    main()
