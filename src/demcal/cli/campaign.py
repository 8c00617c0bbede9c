"""``demcal calibrate``, ``report``, ``export``, ``status`` and ``runs``: a calibration
campaign, run (resumable, stopped cleanly by SIGTERM or SIGINT) and read."""

from __future__ import annotations

import signal
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from demcal.cli.common import (
    app,
    compile_notice,
    console,
    fmt,
    in_range,
    user_errors,
)
from demcal.errors import ConfigError
from demcal.files import check_output_file, check_output_folder


@app.command()
def calibrate(
    config: Annotated[Path | None, typer.Argument(help="Campaign TOML (default: the paper's "
                                                  "SN29 campaign).")] = None,
    out: Annotated[Path, typer.Option(help="Output folder: runs.sqlite, results.json, "
                                      "tables/, campaign.log.")] = Path("calibration"),
    quick: Annotated[bool, typer.Option(help="Fewer, coarser runs: a first look in "
                                        "minutes.")] = False,
    method: Annotated[str | None, typer.Option(help="The particle stage: replicated, paper or "
                                               "bayes (default: the config's).")] = None,
    executor: Annotated[str | None, typer.Option(help="serial, processes or dask "
                                                 "(default: the config's).")] = None,
    workers: Annotated[int | None, typer.Option(help="Worker processes.")] = None,
    init: Annotated[Path | None, typer.Option(help="Write a commented campaign template "
                                              "here and stop.")] = None,
    report: Annotated[bool, typer.Option(help="Write OUT/report.html at the end.")] = True,
    engine: Annotated[str | None, typer.Option(help="builtin or liggghts (default: the "
                                               "config's).")] = None,
    mpi_ranks: Annotated[int | None, typer.Option(help="LIGGGHTS: MPI ranks per "
                                                  "simulation.")] = None,
    dask_timeout_s: Annotated[float | None, typer.Option(
        help="Dask: seconds to wait for the scheduler (default: the config's, 30).")] = None,
    check: Annotated[bool, typer.Option("--check", help="Check the whole campaign (config, "
                                        "bench data, photos, every test's set-up, the store "
                                        "to resume) and stop; nothing is run or "
                                        "written.")] = False,
) -> None:
    """Run the whole calibration chain; run it again to resume where it stopped."""
    import logging

    from demcal.calibration import Campaign, load_campaign, make_executor
    from demcal.calibration.config import MAX_WORKERS, TEMPLATE
    from demcal.calibration.executors import EXECUTORS

    with user_errors():
        if init is not None:
            if init.exists() or init.is_symlink():
                raise ConfigError(f"--init {init}: exists; not overwritten")
            check_output_file(init, "--init")
            init.write_text(TEMPLATE)
            console.print(f"campaign template written to {init}")
            return
        if executor is not None and executor not in EXECUTORS:
            raise ConfigError(f"--executor {executor!r}: allowed {', '.join(EXECUTORS)}")
        if workers is not None:
            in_range("--workers", workers, 1, MAX_WORKERS)
        if dask_timeout_s is not None:
            in_range("--dask-timeout-s", dask_timeout_s, 0.1, 3600, "s")
        cfg = load_campaign(config)
        if method is not None:
            cfg = _with_method(cfg, method)
        if engine is not None or mpi_ranks is not None:
            cfg = _with_engine(cfg, engine, mpi_ranks)
        if quick:
            cfg = cfg.quick()
        ex = cfg.executor
        check_output_folder(out, "--out")
        campaign = Campaign(cfg, out, None)
        campaign.check()  # the whole campaign, before a folder or a worker is made
        if check:
            console.print(f"campaign checked: {config or 'the built-in SN29 campaign'} on "
                          f"engine {cfg.engine}, nothing run")
            return
        logger, handler, pool = logging.getLogger("demcal.calibration"), None, None
        try:
            with _interruptible(out) as stop:
                pool = make_executor(executor or ex.kind, workers or ex.workers, ex.address,
                                     dask_timeout_s or ex.timeout_s)
                stop.append(pool)
                out.mkdir(parents=True, exist_ok=True)
                handler = logging.FileHandler(out / "campaign.log")
                handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s "
                                                       "%(message)s"))
                logger.setLevel(logging.INFO)
                logger.addHandler(handler)
                with _stage_bars() as (progress, say), compile_notice(say):
                    campaign.executor, campaign.progress = pool, progress
                    results = campaign.run()
        finally:
            if pool is not None:
                pool.close()
            if handler is not None:
                logger.removeHandler(handler)
                handler.close()
        _print_campaign(results, out)
        if report:
            from demcal.report import build_report

            console.print(f"report: {build_report(out)}")


class Interrupted(Exception):
    """SIGTERM or SIGINT reached the coordinator of a campaign."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def _interruptible(out: Path):
    """Turn SIGTERM and SIGINT into a clean stop: the workers are stopped at once, what the
    store holds is kept, and one line says how to resume; exit code 128 + the signal."""
    stop: list = []  # the executor to stop, once made

    def interrupt(signum, frame):
        raise Interrupted(signum)

    old = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield stop
    except (Interrupted, KeyboardInterrupt) as err:
        signum = err.signum if isinstance(err, Interrupted) else signal.SIGINT
        for sig, handler in old.items():  # a second signal ends it the usual way
            signal.signal(sig, handler)
        for pool in stop:
            pool.terminate()
        stop.clear()
        typer.echo(f"error: interrupted by {signal.Signals(signum).name}: the runs done are "
                   f"kept in {out / 'runs.sqlite'}; run the same command again to resume",
                   err=True)
        raise typer.Exit(code=128 + signum) from None
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _with_method(cfg, method: str):
    """The campaign with another particle-stage method (validated again)."""
    methods = ("replicated", "paper", "bayes")
    if method not in methods:
        raise ConfigError(f"--method {method!r}: allowed {', '.join(methods)}")
    return _revalidated(cfg, {"particle": {**cfg.particle.model_dump(), "method": method}},
                        "--method")


def _with_engine(cfg, engine: str | None, mpi_ranks: int | None):
    """The campaign on another engine (validated again: LIGGGHTS' limits)."""
    update = {k: v for k, v in (("engine", engine), ("mpi_ranks", mpi_ranks)) if v is not None}
    return _revalidated(cfg, update, "--engine/--mpi-ranks")


def _revalidated(cfg, update: dict, source: str):
    """``cfg`` with ``update`` over its top-level fields, validated as a file would be (an
    error names ``source``)."""
    from pydantic import ValidationError

    from demcal.calibration.config import CampaignConfig
    from demcal.errors import config_error_from_validation

    try:
        return CampaignConfig.model_validate({**cfg.model_dump(), **update})
    except ValidationError as err:
        raise config_error_from_validation(err, source) from None


@contextmanager
def _stage_bars():
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress("{task.description}", BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=Console(stderr=True)) as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(stage, total=total)
            bar.update(tasks[stage], completed=done, total=total)
        yield progress, lambda text: bar.console.print(text, highlight=False)


def _print_campaign(results, out: Path) -> None:
    """The calibrated set, its verification and how well the repose angle pins it."""
    t = Table(title=f"calibrated parameters ({results.material} on {results.wall_material})")
    for col in ("pair", "restitution", "static friction", "rolling friction"):
        t.add_column(col, justify="right")
    for v, label in ((results.particle_wall, "particle-wall (e, A2, A3)"),
                     (results.particle_particle, "particle-particle (B1, B2, B3)")):
        t.add_row(label, fmt(v.restitution), fmt(v.static_friction),
                  fmt(v.rolling_friction))
    console.print(t)
    ver = results.verification
    if ver:
        ci = ver.ci95_deg
        interval = (f", 95 % interval {ci[0]:.2f}-{ci[1]:.2f} (target "
                    f"{'inside' if ver.target_in_ci else 'OUTSIDE'})"
                    if ver.std_deg is not None else "")
        console.print(f"repose verification, {len(ver.replicates_deg)} fresh piles: mean "
                      f"{ver.mean_deg:.2f} deg{interval} against {ver.target_deg:g} deg; "
                      f"per-pile mean relative error {ver.mean_relative_error_percent:.2f} %")
    particle = results.stages.particle
    ref = particle.refinement if particle else None
    u = particle.uncertainty if particle else None
    bayes = particle.bayes if particle else None
    if u:
        b3 = u.rolling_friction_interval
        held = "posterior 95 %, B1 and B2 varying" if bayes else "B1, B2 held"
        console.print(f"{'surrogate' if bayes else 'model'} at the set: {u.predicted_deg:.2f} "
                      f"deg, 95 % interval {u.ci95_deg[0]:.2f}-{u.ci95_deg[1]:.2f}; B3 "
                      f"consistent with the target: {b3[0]:.4g}-{b3[1]:.4g} ({held})")
        if u.total_half_width_deg is not None:
            bound = ("" if u.information_bound_deg is None else
                     f" (no estimate from these {u.piles} piles could state less than "
                     f"±{u.information_bound_deg:.2f})")
            console.print(f"simulated mean at the set ±{u.half_width_deg:.2f} deg{bound}; "
                          f"with the bench target's uncertainty ±{u.total_half_width_deg:.2f} "
                          f"deg. {u.target_note}")
    ident = particle.identifiability if particle else None
    if ident:
        for sentence in ident.sentences:
            console.print(sentence, highlight=False)
    if results.protocol:
        console.print(results.protocol["lift_speed_note"])
    lift = particle.lift_speed if particle else None
    if lift:
        for sh in lift.speeds:
            flag = "[yellow]beyond B3's interval[/yellow]" if sh.beyond_interval else \
                "within B3's interval"
            console.print(f"lift at {sh.lift_speed_m_s:g} m/s: angle {sh.shift_deg:+.2f} deg "
                          f"({sh.shift_ci95_deg[0]:+.2f} to {sh.shift_ci95_deg[1]:+.2f}), B3 "
                          f"{sh.rolling_friction:.4g}, {flag}")
    if results.posterior:
        post = results.posterior
        console.print("posterior mean ± std (95 % interval): " + "; ".join(
            f"{label} {post.mean[k]:.4g} ± {post.std[k]:.2g} ({post.ci95[k][0]:.4g}-"
            f"{post.ci95[k][1]:.4g})" for k, label in (("restitution", "B1"),
                                                      ("static_friction", "B2"),
                                                      ("rolling_friction", "B3"))))
    if bayes and not bayes.met:
        console.print(f"[yellow]the particle budget ({bayes.budget} simulations) was spent "
                      "before the interval reached its tolerance (" + ", ".join(
                          f"{r.name} ±{(r.ci95[1] - r.ci95[0]) / 2:.2f}, asked "
                          f"±{r.tolerance:g}" for r in bayes.responses)
                      + "): raise \\[particle] budget to narrow it")
    joint = particle.responses if particle else None
    if joint:
        for name, r in joint.by_response.items():
            console.print(f"{name} ({r.test}): predicted {r.predicted:.4g} ({r.ci95[0]:.4g}-"
                          f"{r.ci95[1]:.4g}) for the bench's {r.target:.4g}", highlight=False)
        if not joint.refinement.met:
            console.print(f"[yellow]the particle budget ({joint.refinement.budget} piles) was "
                          "spent before every interval reached its tolerance: raise "
                          "\\[particle] budget to narrow it")
    if ref and not ref.met:
        console.print(f"[yellow]the particle budget ({ref.budget} simulations) was spent "
                      f"before the interval reached ±{ref.tolerance_deg:g} deg (it is "
                      f"±{ref.half_width_deg:.2f}): raise \\[particle] budget to narrow it")
    n = results.runs
    console.print(f"{n.distinct} distinct simulations ({n.simulated} simulated now, "
                  f"{n.reused} reused from the store), {n.wall_time_s:.0f} s; results in "
                  f"{out / 'results.json'}")


@app.command("report")
def report_command(outdir: Annotated[Path, typer.Argument(help="A campaign's output folder "
                                                          "(finished or still running).")]
                   ) -> None:
    """Write OUTDIR/report.html: the calibration as tables and figures, one self-contained
    page (figures also in OUTDIR/figures as PNG and SVG, tables in OUTDIR/tables as CSV)."""
    from demcal.report import build_report

    with user_errors():
        console.print(f"report: {build_report(outdir)}")


@app.command("export")
def export_command(
    outdir: Annotated[Path, typer.Argument(help="A campaign's output folder.")],
    to: Annotated[str, typer.Option("--to", help="liggghts, yade, edem or json.")] = "json",
    file: Annotated[Path | None, typer.Option("--file", help="Write here (default: "
                                              "OUTDIR/calibrated.<ext>); - prints it.")]
    = None,
) -> None:
    """The calibrated materials and pairs for another DEM engine (docs/export.md)."""
    from demcal.io.export import SUFFIX, CalibratedSet

    with user_errors():
        if to not in SUFFIX:
            raise ConfigError(f"--to {to!r}: allowed {', '.join(SUFFIX)}")
        if file is not None and str(file) != "-":
            check_output_file(file, "--file")
        text = CalibratedSet.from_campaign(outdir).write(to)
        if file is not None and str(file) == "-":
            typer.echo(text, nl=False)
            return
        path = file or outdir / f"calibrated{SUFFIX[to]}"
        try:
            path.write_text(text)
        except OSError as err:
            raise ConfigError(f"--file {path}: cannot write ({err.strerror})") from None
        console.print(f"{to}: {path}")



@app.command()
def status(outdir: Annotated[Path, typer.Argument(help="A campaign's output folder.")]) -> None:
    """Stages, progress and failures of a campaign."""
    with user_errors():
        store = _open_store(outdir)
        t = Table(title=f"campaign {outdir}")
        for col in ("stage", "planned", "succeeded", "failed"):
            t.add_column(col, justify="right")
        for name, total, ok, bad in store.stages():
            t.add_row(name, str(total), str(ok), str(bad))
        console.print(t)
        for run in store.runs():
            if run.status == "failed":
                console.print(f"failed: {run.stage} seed {run.seed} (attempts {run.attempts}): "
                              f"{run.error}")
        done = (outdir / "results.json").exists()
        console.print("finished: results.json written" if done else "not finished")


@app.command()
def runs(outdir: Annotated[Path, typer.Argument(help="A campaign's output folder.")],
         as_csv: Annotated[bool, typer.Option("--csv", help="CSV on stdout.")] = False) -> None:
    """The runs table of a campaign."""
    with user_errors():
        store = _open_store(outdir)
        if as_csv:
            store.export_csv(sys.stdout)
            return
        t = Table(title=f"runs of {outdir}")
        for col in ("stage", "experiment", "seed", "status", "wall s"):
            t.add_column(col)
        for r in store.runs():
            t.add_row(r.stage, r.experiment, str(r.seed), r.status,
                      "" if r.wall_time_s is None else f"{r.wall_time_s:.1f}")
        console.print(t)


def _open_store(outdir: Path):
    """A campaign folder's run store, for reading."""
    from demcal.calibration import RunStore

    if outdir.exists() and not outdir.is_dir():
        raise ConfigError(f"{outdir}: not a folder, expected a campaign's output folder")
    if not (outdir / "runs.sqlite").exists():
        raise ConfigError(f"{outdir}: no runs.sqlite (not a campaign folder)")
    return RunStore(outdir / "runs.sqlite")
