"""The engine's warm-up compiles the step loops the bench tests run: after it, a bench test
adds no specialisation to any kernel (numba's dispatchers list what they hold, compiled or
loaded from the cache, so the check does not depend on the cache's state; a kernel compiled
within a cached caller lists none: the step loops, ``run_steps``'s specialisations, are what
it checks, with the kernels Python calls)."""

import ast
import os
import re
import subprocess
import sys

import numba
import pytest
from numba.core.registry import CPUDispatcher

from demcal.engine import insertion, integrate, pairs, steps, wall_contacts
from demcal.engine.jit import COMPILE
from demcal.engine.warm import BENCH_KINDS, KINDS, plan, warm_up
from demcal.errors import ConfigError
from demcal.experiments import (
    EXPERIMENTS,
    CylinderLiftReposeTest,
    DropTest,
    InclineRollTest,
    InclineSlideTest,
)


def held() -> dict[str, set]:
    """Every engine kernel's specialisations in this process."""
    return {f"{m.__name__}.{name}": set(d.signatures)
            for m in (steps, pairs, wall_contacts, integrate, insertion)
            for name, d in vars(m).items() if isinstance(d, CPUDispatcher)}


def test_after_the_warm_up_no_bench_test_adds_a_specialisation():
    warm_up(("standard",), (1,), BENCH_KINDS)
    before = held()
    for test in (DropTest(), InclineRollTest(),
                 InclineSlideTest(start_angle_deg=25.0, tilt_rate_deg_s=4.0),
                 CylinderLiftReposeTest(cylinder_height_mm=40.0, lift_speed_m_s=0.05)):
        test.run()
    added = {k: v - before.get(k, set()) for k, v in held().items()}
    assert {k: v for k, v in added.items() if v} == {}


def test_each_bench_test_names_a_loop_the_warm_up_knows():
    for test in (DropTest, InclineRollTest, InclineSlideTest, CylinderLiftReposeTest):
        assert test.engine_loop in BENCH_KINDS
    for test in EXPERIMENTS.values():
        assert test.engine_loop in KINDS


def test_a_drop_compiles_no_pair_thread_or_other_law_code(tmp_path):
    """``demcal experiment drop`` with a cold cache compiles no kernel of pairs, threads or
    the other rolling laws (a run compiles what it needs), says it compiles, and reports
    the compile apart from the run's wall time. (A kernel loaded from the cache within its
    caller lists no specialisation: hence the cold cache, ~20 s.)"""
    code = ("from demcal.cli import app; app(['experiment', 'drop'], standalone_mode=False)\n"
            "from numba.core.registry import CPUDispatcher\n"
            "from demcal.engine import integrate, pairs, steps, wall_contacts\n"
            "print(sorted(f'{m.__name__}.{k}' for m in (integrate, pairs, steps, "
            "wall_contacts) for k, d in vars(m).items() "
            "if isinstance(d, CPUDispatcher) and d.signatures))\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env)
    # the CLI said it compiles, once, and reported the compile apart from the wall time
    assert run.stderr.count("compiling the DEM engine for this machine") == 1, run.stderr
    assert re.search(r"compiled the engine in \d+\.\d s \(not in 'wall s'\); cached in "
                     + re.escape(str(tmp_path)), " ".join(run.stdout.split())), run.stdout
    out = run.stdout.strip().splitlines()[-1]
    held_now = {name.removeprefix("demcal.engine.") for name in ast.literal_eval(out)}
    assert "steps.run_steps" in held_now and "wall_contacts._wall_hits" in held_now
    never = {"steps.team_steps", "steps.team_member", "steps.finish_forces_parallel",
             "pairs.pair_chunk", "pairs.pair_chunks_parallel", "pairs._pair_contacts_standard",
             "integrate.drift_parallel", "wall_contacts._wall_contacts_cdt",
             "wall_contacts._wall_contacts_epsd"}
    assert held_now & never == set()


def test_the_plan_runs_a_kind_without_pairs_on_one_thread():
    most = numba.config.NUMBA_NUM_THREADS
    entries = plan(("standard",), (1, most), list(KINDS))
    assert ("sphere", "standard", 1) in entries and ("clump", "standard", 1) in entries
    assert not any(k in ("sphere", "clump") and t > 1 for k, _, t in entries)
    assert all(("pile", "standard", t) in entries for t in {1, most})


@pytest.mark.parametrize("laws, threads, kinds, field", [
    (("spring",), (1,), ("sphere",), "rolling_model = 'spring'"),
    (("standard",), (0,), ("sphere",), "threads = 0"),
    (("standard",), (1,), ("heap",), "kind 'heap'"),
])
def test_a_bad_plan_names_its_field(laws, threads, kinds, field):
    with pytest.raises(ConfigError, match=field):
        plan(laws, threads, kinds)


def test_the_compile_clock_counts_only_compiles():
    """Loading what this process already holds is no compile."""
    warm_up(("standard",), (1,), ("sphere",))
    seconds, kernels = COMPILE.seconds, COMPILE.kernels
    warm_up(("standard",), (1,), ("sphere",))
    assert (COMPILE.seconds, COMPILE.kernels) == (seconds, kernels)
