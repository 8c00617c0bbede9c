"""``demcal engine warm-up``: the built-in engine's step loops compiled ahead."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from demcal import __version__
from demcal.cli.common import (
    app,
    console,
    in_range,
    user_errors,
)

engine_app = typer.Typer(help="The built-in DEM engine's compiled step loops.",
                         no_args_is_help=True)
app.add_typer(engine_app, name="engine")


@engine_app.command("warm-up")
def engine_warm_up(
    law: Annotated[list[str] | None, typer.Option(
        "--law", help="Rolling law; repeat for more, 'all' for every law the engine runs "
        "(default: standard).")] = None,
    threads: Annotated[int | None, typer.Option(
        help="Threads of the parallel loops, beside the serial ones (default: this "
        "machine's count; 1: serial only, as a campaign's workers run).")] = None,
    kind: Annotated[list[str] | None, typer.Option(
        "--kind", help="Kind of run; repeat for more, 'all' for every kind (default: the "
        "bench tests': sphere, clump, pile).")] = None,
) -> None:
    """Compile the engine's step loops ahead of runs, once per machine and demcal version
    (numba caches them): before a campaign, in a container build, on a cluster node."""
    import time

    import numba
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from demcal.contact.rolling import laws_for
    from demcal.engine.jit import cache_folder
    from demcal.engine.warm import BENCH_KINDS, KINDS, plan, warm

    with user_errors():
        laws = list(laws_for("builtin")) if law and "all" in law else law or ["standard"]
        kinds = list(KINDS) if kind and "all" in kind else kind or list(BENCH_KINDS)
        most = numba.config.NUMBA_NUM_THREADS
        if threads is not None:
            in_range("--threads", threads, 1, most)
        entries = plan(laws, {1, threads or most}, kinds)
        t = Table(title=f"engine step loops (demcal {__version__})")
        for col in ("kind", "run", "rolling law", "threads", "compile s"):
            t.add_column(col, justify="left" if col in ("kind", "run") else "right")
        t0 = time.perf_counter()
        done = []
        with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                      console=Console(stderr=True), transient=True) as bar:
            task = bar.add_task("", total=len(entries))
            for k, (name, rolling, count) in enumerate(entries):
                bar.update(task, description=f"{k + 1}/{len(entries)}: {name}, {rolling}, "
                           f"{count} thread(s)")
                done.append(warm(name, rolling, count))
                w = done[-1]
                t.add_row(w.kind, KINDS[w.kind][0], w.law, str(w.threads),
                          f"{w.compile_s:.1f}")
        console.print(t)
        compiled = sum(w.compile_s for w in done)
        console.print(f"{len(done)} loops ready in {time.perf_counter() - t0:.1f} s, "
                      f"{compiled:.1f} s of it compiling (0: the cache held them); cache: "
                      f"{cache_folder()}", highlight=False)
