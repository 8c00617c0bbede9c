"""Where the engine's compile time goes: per kernel and specialisation, per kind of run.

Usage: python benchmarks/compile_profile.py [--scenario NAME ...] [--top N]

Each scenario runs in a fresh process with an empty numba cache (``NUMBA_CACHE_DIR`` in a
temporary folder) and records numba's ``numba:compile`` events: one per specialisation
compiled, nested as the compiler reaches the kernels a kernel calls. A kernel's *self* time
is its event's duration less the nested ones. Scenarios:

- ``drop``: ``DropTest`` (one sphere on a plane, `standard` rolling);
- ``roll``: ``InclineRollTest`` (one sphere, time-dependent gravity);
- ``slide``: ``InclineSlideTest`` (a 2 x 2 clump);
- ``repose``: a small ``CylinderLiftReposeTest`` (a plate and a cylinder, ~100 spheres);
- ``box2``: 1,000 spheres in a box of planes on 2 threads (the parallel kernels, the team);
- ``epsd``, ``cdt``: the drop with the other rolling laws.

Prints, per scenario, the wall time of the run and the compile's total, then the kernels by
self time summed over the scenarios, each scenario's share.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
import numba.core.event as ev

events = []
class Recorder(ev.Listener):
    def on_start(self, e):
        events.append((time.perf_counter(), True, e))
    def on_end(self, e):
        events.append((time.perf_counter(), False, e))
ev.register("numba:compile", Recorder())
t0 = time.perf_counter()
exec(sys.argv[1])
wall = time.perf_counter() - t0
stack, rows = [], []
for t, start, e in events:
    if start:
        stack.append([t, 0.0, e])
        continue
    t_start, nested, e = stack.pop()
    total = t - t_start
    d = e.data["dispatcher"]
    name = f"{d.py_func.__module__.removeprefix('demcal.engine.')}.{d.py_func.__qualname__}"
    rows.append((name, total, total - nested))
    if stack:
        stack[-1][1] += total
print(json.dumps({"wall": wall, "rows": rows}))
"""

SCENARIOS = {
    "drop": "from demcal.experiments import DropTest; DropTest().run()",
    "roll": "from demcal.experiments import InclineRollTest; InclineRollTest().run()",
    "slide": ("from demcal.experiments import InclineSlideTest; "
              "InclineSlideTest(start_angle_deg=25.0, tilt_rate_deg_s=4.0).run()"),
    "repose": ("from demcal.experiments import CylinderLiftReposeTest; "
               "CylinderLiftReposeTest(cylinder_height_mm=40.0, lift_speed_m_s=0.05).run()"),
    "box2": ("import sys; sys.path.insert(0, {bench!r}); import engine; "
             "engine.run_demcal(engine.box_case(1000, 200, 200), threads=2)"),
    "epsd": "from demcal.experiments import DropTest; DropTest(rolling_model='epsd').run()",
    "cdt": ("from demcal.experiments import DropTest; "
            "DropTest(rolling_model='cdt_relative').run()"),
}


def profile(name: str) -> dict:
    here = os.path.dirname(os.path.abspath(__file__))
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", CHILD,
                              SCENARIOS[name].format(bench=here)], env=env,
                             capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", action="append", choices=list(SCENARIOS))
    parser.add_argument("--top", type=int, default=25, help="kernels listed")
    args = parser.parse_args()
    names = args.scenario or list(SCENARIOS)
    results = {}
    print("| scenario | wall s (cold cache) | compile s | specialisations |")
    print("| --- | --- | --- | --- |")
    for name in names:
        r = results[name] = profile(name)
        compiled = sum(s for _, _, s in r["rows"])
        print(f"| {name} | {r['wall']:.1f} | {compiled:.1f} | {len(r['rows'])} |", flush=True)
    kernels: dict[str, dict[str, float]] = {}
    for name, r in results.items():
        for kernel, _, self_s in r["rows"]:
            kernels.setdefault(kernel, {}).setdefault(name, 0.0)
            kernels[kernel][name] += self_s
    print(f"\n| kernel (self s) | {' | '.join(names)} |")
    print("| --- |" + " --- |" * len(names))
    ranked = sorted(kernels.items(), key=lambda kv: -max(kv[1].values()))
    for kernel, by in ranked[:args.top]:
        print(f"| {kernel} | " + " | ".join(f"{by.get(n, 0.0):.1f}" for n in names) + " |")


if __name__ == "__main__":
    main()
