"""The same bench tests on both engines: demcal's own and LIGGGHTS (docs/validation.md).

Each row runs one experiment, with the same config, parameters and seed, on the built-in
engine and on LIGGGHTS (``engine = "liggghts"``), with the same rolling law where both have
it (epsd, cdt) and the paper's standard law on the built-in engine beside them. Prints a
markdown table: value on each engine, the difference, wall time on each.
Usage: ``python benchmarks/crosscheck.py [--part drop|slide|roll|repose|steps|all]
[--seeds 3] [--ranks 1]``; ``--part seeds --roll epsd --first 8 --seeds 5`` prints the
repose angle per seed on both engines (seeds ``first`` … of those spawned from 0);
``--repose-piles 24 [--roll epsd]`` the repose angle at the paper's parameters as a
measurement: the mean of that many piles on each engine (the same seeds), each with its
95 % t interval, and their difference with its Welch and paired intervals.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy import stats

from demcal.experiments import (
    ContactParameters,
    CylinderLiftReposeTest,
    DropTest,
    InclineRollTest,
    InclineSlideTest,
    PileNotSettledError,
    replicate_seeds,
)
from demcal.liggghts.deck import time_step

PAPER = ContactParameters()  # the paper's final parameters


def timed(test, params=PAPER, seed=0):
    t0 = time.perf_counter()
    try:
        r = test.run(params, seed)
    except PileNotSettledError as err:
        return None, time.perf_counter() - t0, str(err)[:60]
    return r, time.perf_counter() - t0, ""


def row(name, key, make, unit="", params=PAPER, seeds=(0,), rolls=("epsd",), ranks=1):
    for roll in rolls:
        out = {}
        for engine in ("builtin", "liggghts"):
            extra = {"mpi_ranks": ranks} if engine == "liggghts" else {}
            vals, secs = [], 0.0
            for s in seeds:
                r, t, _ = timed(make(engine=engine, rolling_model=roll, **extra), params, s)
                secs += t
                vals.append(r.values[key] if r else np.nan)
            out[engine] = (np.array(vals), secs)
        b, lg = out["builtin"][0], out["liggghts"][0]
        diff = np.nanmean(lg) - np.nanmean(b)
        rel = f" ({100 * diff / np.nanmean(b):+.1f} %)" if np.nanmean(b) else ""

        def fmt(v):
            if len(v) == 1:
                return f"{v[0]:.3f}"
            return f"{np.nanmean(v):.2f} ± {np.nanstd(v, ddof=1):.2f} ({len(v)} seeds)"

        print(f"| {name} | {roll} | {fmt(b)} | {fmt(lg)} | {diff:+.3f}{unit}{rel} | "
              f"{out['builtin'][1]:.1f} | {out['liggghts'][1]:.1f} |", flush=True)


def per_seed(roll: str, first: int, count: int) -> None:
    print("| seed | rolling law | demcal (°) | LIGGGHTS (°) | beans demcal / LIGGGHTS |")
    print("|---|---|---|---|---|")
    for s in replicate_seeds(0, first + count)[first:]:
        out = [CylinderLiftReposeTest(engine=e, rolling_model=roll).run(PAPER, s).values
               for e in ("builtin", "liggghts")]
        print(f"| {s} | {roll} | {out[0]['repose_angle_deg']:.2f} | "
              f"{out[1]['repose_angle_deg']:.2f} | {out[0]['n_filled']} / "
              f"{out[1]['n_filled']} |", flush=True)


def _t_half(values) -> float:
    v = np.asarray(values, dtype=float)
    return float(stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size))


def repose_power(roll: str, piles: int, log: Path) -> None:
    """``piles`` repose piles at the paper's set on both engines, the same seeds; every
    pile kept in ``log`` (JSON, rewritten after each pile: a rerun continues)."""
    done = json.loads(log.read_text()) if log.exists() else {}
    seeds = replicate_seeds(0, piles)
    for engine in ("builtin", "liggghts"):
        rows = done.setdefault(engine, {})
        for s in seeds:
            if str(s) in rows:
                continue
            t0 = time.perf_counter()
            v = CylinderLiftReposeTest(engine=engine, rolling_model=roll).run(PAPER, s).values
            rows[str(s)] = {"four": v["repose_angle_deg"],
                            "azimuths": v["repose_angle_azimuthal_deg"],
                            "beans": v["n_filled"], "s": time.perf_counter() - t0}
            log.write_text(json.dumps(done, indent=1))
    print("| angle | rolling law | piles | demcal ° (95 %) | LIGGGHTS ° (95 %) | "
          "LIGGGHTS − demcal ° (Welch 95 %) | paired (95 %) | within the combined "
          "interval | s per pile demcal / LIGGGHTS |")
    print("|---|---|---|---|---|---|---|---|---|")
    for key, name in (("azimuths", "all-azimuth"), ("four", "4-flank")):
        a = np.array([done["builtin"][str(s)][key] for s in seeds])
        b = np.array([done["liggghts"][str(s)][key] for s in seeds])
        welch = stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
        paired = stats.ttest_rel(b, a).confidence_interval(0.95)
        diff = b.mean() - a.mean()
        combined = np.hypot(_t_half(a), _t_half(b))
        secs = [np.mean([done[e][str(s)]["s"] for s in seeds]) for e in ("builtin", "liggghts")]
        print(f"| {name} | {roll} | {a.size} | {a.mean():.2f} ± {_t_half(a):.2f} | "
              f"{b.mean():.2f} ± {_t_half(b):.2f} | {diff:+.2f} ({welch.low:+.2f} to "
              f"{welch.high:+.2f}) | {paired.low:+.2f} to {paired.high:+.2f} | "
              f"{'yes' if abs(diff) <= combined else 'no'} (±{combined:.2f}) | "
              f"{secs[0]:.0f} / {secs[1]:.0f} |", flush=True)


def header():
    print("| test | rolling law | demcal | LIGGGHTS | LIGGGHTS − demcal | demcal s | "
          "LIGGGHTS s |")
    print("|---|---|---|---|---|---|---|")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", action="append",
                    choices=["drop", "slide", "roll", "repose", "steps", "seeds", "all"])
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--roll", default="epsd")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--repose-piles", type=int, default=0)
    ap.add_argument("--log", type=Path, default=Path("bench-out/crosscheck_repose.json"))
    a = ap.parse_args()
    if a.repose_piles:
        if a.repose_piles < 2:
            ap.error(f"--repose-piles {a.repose_piles}: at least 2 (an interval needs them)")
        a.log.parent.mkdir(parents=True, exist_ok=True)
        repose_power(a.roll, a.repose_piles, a.log)
        return
    parts = set(a.part or ["all"])
    if "seeds" in parts:
        per_seed(a.roll, a.first, a.seeds)
        return
    every = "all" in parts
    header()
    if every or "drop" in parts:
        row("drop: rebound height (mm), e = 0.474", "rebound_height_mm", DropTest, " mm",
            rolls=("epsd",), ranks=a.ranks)
        row("drop: restitution from velocities", "restitution", DropTest, rolls=("epsd",),
            ranks=a.ranks)
    if every or "steps" in parts:  # e against the drop height, at the default step and a tenth
        drop = DropTest()
        dt = time_step(drop.model(PAPER), drop._setup()[0], None)
        for frac in (1.0, 0.1):
            for height in (50.0, 100.0, 150.0, 200.0, 250.0):
                row(f"drop {height:g} mm: restitution, dt = {frac:g} x default", "restitution",
                    lambda frac=frac, height=height, **k: DropTest(
                        time_step_s=frac * dt, release_height_mm=height, **k), ranks=a.ranks)
    if every or "slide" in parts:
        row("slide: onset (deg), A2 = 0.496", "slide_angle_deg", InclineSlideTest, " deg",
            rolls=("epsd",), ranks=a.ranks)
    if every or "roll" in parts:
        row("roll: onset (deg), A3 = 0.0361", "roll_angle_deg", InclineRollTest, " deg",
            rolls=("epsd", "cdt_relative"), ranks=a.ranks)
    if every or "repose" in parts:
        seeds = replicate_seeds(0, a.seeds)
        row("repose angle (deg), paper's B1-B3", "repose_angle_deg", CylinderLiftReposeTest,
            " deg", seeds=seeds, rolls=("epsd", "cdt_relative"), ranks=a.ranks)


if __name__ == "__main__":
    main()
