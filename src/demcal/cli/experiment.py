"""``demcal experiment NAME``: one virtual bench test, or replicates of it, on the SN29
defaults or a calibrated set."""

from __future__ import annotations

import json
import math
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from demcal.cli.common import (
    MAX_SEED,
    app,
    compile_notice,
    console,
    fmt,
    in_range,
    user_errors,
)
from demcal.errors import ConfigError
from demcal.files import check_output_file, check_output_folder
from demcal.materials import (
    Summary,
)

# The headline value of each experiment, for the table.
_HEADLINE = {"drop": ("rebound_height_mm", "restitution"), "slide": ("slide_angle_deg",),
             "roll": ("roll_angle_deg",), "repose": ("repose_angle_deg",
                                                     "repose_angle_std_deg",
                                                     "repose_angle_azimuthal_deg", "n_filled"),
             "discharge": ("discharge_rate_kg_s", "discharge_time_s", "bulk_density_kg_m3",
                           "n_filled"),
             "collision": ("restitution", "restitution_std")}


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def experiment(
    ctx: typer.Context,
    name: Annotated[str, typer.Argument(help="drop, slide, roll, repose, discharge or collision.")],
    seed: Annotated[int, typer.Option("--seed", help="Seed of the first replicate.")] = 0,
    replicates: Annotated[int, typer.Option("--replicates", help="Runs with independent "
                                            "seeds spawned from --seed.")] = 1,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per replicate.")]
    = False,
    vtk: Annotated[Path | None, typer.Option("--vtk", help="Write ParaView snapshots "
                                             "(particles.pvd, walls.pvd) and the final pile "
                                             "(pile.csv) into this folder.")] = None,
    vtk_every: Annotated[int, typer.Option("--vtk-every", help="Steps between snapshots.")]
    = 2000,
    pile_csv: Annotated[Path | None, typer.Option("--pile-csv", help="Write the final "
                                                  "particle positions (mm) to this CSV.")]
    = None,
    calibrated: Annotated[Path | None, typer.Option(
        "--calibrated", help="Start from a calibrated set (demcal export --to json); "
        "parameter options override it.")] = None,
) -> None:
    """Run a virtual bench test on the SN29 defaults. Further options set contact
    parameters (--e, --A2, --A3, --B1, --B2, --B3 or their field names, e.g.
    --wall-restitution) and config fields (e.g. --lift-speed-m-s 0.01)."""
    from demcal.experiments import EXPERIMENTS, ContactParameters, run_seeds
    from demcal.io.tables import write_pile_csv
    from demcal.io.vtk import VtkSeries

    with user_errors():
        if name not in EXPERIMENTS:
            raise ConfigError(f"experiment {name!r}: unknown (allowed: "
                              f"{', '.join(EXPERIMENTS)})")
        cls = EXPERIMENTS[name]
        params, config = _experiment_options(ctx.args, cls)
        in_range("--replicates", replicates, 1, MAX_REPLICATES)
        in_range("--seed", seed, 0, MAX_SEED)
        in_range("--vtk-every", vtk_every, 1, 10**9, "steps")
        test = cls(config)
        if vtk is not None and not test.engine.observers:
            raise ConfigError("--vtk: snapshots are of the built-in engine; with --engine "
                              "liggghts, use --pile-csv for the final pile")
        if pile_csv is not None and name not in ("repose", "discharge"):
            raise ConfigError(f"--pile-csv: only the repose and discharge tests leave a "
                              f"pile; {name} has none to write")
        if pile_csv is not None:
            check_output_file(pile_csv, "--pile-csv")
        if vtk is not None:
            check_output_folder(vtk, "--vtk")
        if calibrated is not None:
            from demcal.io.export import CalibratedSet

            contact = CalibratedSet.from_json(calibrated).contact_parameters()
        else:
            contact = ContactParameters.from_records(test.particle.name, test.wall.name)
        contact = ContactParameters.of({**contact.model_dump(), **params})
        seeds = run_seeds(seed, replicates)
        results = []
        with _progress(not as_json) as watch:
            for k, s in enumerate(seeds):
                observers = ([watch(f"{name} {k + 1}/{len(seeds)}")] if test.engine.observers
                             else [])
                folder = None if vtk is None else vtk if len(seeds) == 1 else \
                    vtk / f"replicate_{k + 1}"
                if folder is not None:
                    observers.append((vtk_every, VtkSeries(folder)))
                result = test.run(contact, s, observers=observers)
                results.append(result)
                pos, rad = result.arrays.get("position"), result.arrays.get("radius")
                if pos is not None and pile_csv is not None:
                    write_pile_csv(pile_csv if len(seeds) == 1 else pile_csv.with_name(
                        f"{pile_csv.stem}_{k + 1}{pile_csv.suffix}"), pos, rad)
                if pos is not None and folder is not None:
                    write_pile_csv(folder / "pile.csv", pos, rad)
        if as_json:
            typer.echo(json.dumps([r.to_json() for r in results], indent=2))
        else:
            _print_results(name, results)


MAX_REPLICATES = 1000  # piles a command runs: more is a campaign, not a bench test


def _experiment_options(args: list[str], cls) -> tuple[dict, dict]:
    """``--key value`` pairs: contact parameters (paper symbols or field names) and config
    fields of ``cls``; anything else is refused."""
    from demcal.experiments import PAPER_SYMBOLS, ContactParameters

    contact_fields = set(ContactParameters.model_fields)
    config_fields = set(cls.Config.model_fields)
    params, config = {}, {}
    i = 0
    while i < len(args):
        raw = args[i]
        if not raw.startswith("--") or i + 1 >= len(args):
            raise ConfigError(f"option {raw!r}: expected --name value (contact parameters "
                              f"{', '.join(PAPER_SYMBOLS)} or config fields "
                              f"{', '.join(sorted(f.replace('_', '-') for f in config_fields))})")
        key = raw[2:]
        field = PAPER_SYMBOLS.get(key, key.replace("-", "_"))
        if field in contact_fields:
            try:
                params[field] = float(args[i + 1])
            except ValueError:
                raise ConfigError(f"--{key} {args[i + 1]!r}: must be a number") from None
        elif field in config_fields:
            config[field] = args[i + 1]
        else:
            raise ConfigError(f"option --{key}: unknown for {cls.name} (contact parameters "
                              f"{', '.join(PAPER_SYMBOLS)}; config fields "
                              f"{', '.join(sorted(f.replace('_', '-') for f in config_fields))})")
        i += 2
    return params, config

@contextmanager
def _progress(show: bool):
    """An observer factory: a spinner with the simulated time of the running replicate,
    and the compile notice."""
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    err = Console(stderr=True)
    if not show:
        with compile_notice(lambda text: err.print(text, highlight=False)):
            yield lambda label: (10_000, lambda sim: None)
        return
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                  console=err, transient=True) as bar:
        task = bar.add_task("starting")

        def watch(label):
            return 2_000, lambda sim: bar.update(task, description=f"{label}: simulated "
                                                 f"{sim.time:.2f} s, {sim.state.n} particles")
        with compile_notice(lambda text: bar.console.print(text, highlight=False),
                             lambda text: bar.update(task, description=text)):
            yield watch


def _print_results(name: str, results) -> None:
    heads = _HEADLINE[name]
    cfg = results[0].config
    t = Table(title=f"{name} experiment on {results[0].engine_version} "
              f"({cfg.get('rolling_model')} rolling)")
    for col in ("seed", *heads, "particles", "steps", "simulated s", "wall s"):
        t.add_column(col, justify="right")
    for r in results:
        t.add_row(str(r.seed), *(fmt(r.values[h]) for h in heads), str(r.n_particles),
                  f"{r.steps:,}", f"{r.simulated_time_s:.2f}", f"{r.wall_time_s:.1f}")
    console.print(t)
    if name == "repose":
        for r in results:
            by = ", ".join(f"{k} {v:.2f}" for k, v in r.values["repose_angle_by_direction_deg"]
                           .items())
            console.print(f"seed {r.seed}: by direction (deg) {by}")
    if len(results) > 1:
        from scipy import stats

        main = Summary.of([r.values[heads[0]] for r in results])
        half = float(stats.t.ppf(0.975, main.n - 1)) * main.std / math.sqrt(main.n)
        console.print(f"{heads[0]}: mean {main.mean:.4g}, std {main.std:.3g} over {main.n} "
                      f"replicates; 95 % interval of the mean {main.mean - half:.4g} to "
                      f"{main.mean + half:.4g}")
    compiled = sum(r.compile_time_s for r in results)
    if compiled > 0:
        from demcal.engine.jit import cache_folder

        console.print(f"compiled the engine in {compiled:.1f} s (not in 'wall s'); cached in "
                      f"{cache_folder()}", highlight=False)
