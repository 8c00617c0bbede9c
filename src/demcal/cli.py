"""The ``demcal`` command line: thin commands that load input, call the library, print.

Every ``DemcalError`` becomes one line on stderr and exit code 2; no traceback.
"""

from __future__ import annotations

import json
import math
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

from demcal import __version__
from demcal.doe.designs import DESIGNS
from demcal.errors import ConfigError, DemcalError
from demcal.files import check_output_file, check_output_folder
from demcal.io.display import QUANTITIES, field_name, record_value
from demcal.materials import (
    MaterialProperties,
    Summary,
    available_materials,
    builtin_interactions,
    builtin_measurements,
    derive_properties,
    load_interaction,
    load_material,
    load_measurements,
    save_material,
)
from demcal.materials.shapes import MAX_SPHERES

# typer's usage errors, whether it vendors click or uses it: found from its public class
_USAGE_ERROR, _CLICK_EXCEPTION = (
    next(c for c in typer.BadParameter.__mro__ if c.__name__ == name)
    for name in ("UsageError", "ClickException"))


class _OneLineErrors(TyperGroup):
    """The command line's usage errors (a missing option, a value of the wrong type) as
    one ``error:`` line and exit code 2, like every other bad input."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
        except _USAGE_ERROR as err:
            if type(err).__name__ == "NoArgsIsHelpError":  # bare `demcal`: the help
                err.show()
                code = err.exit_code
            else:
                where = f" (see {err.ctx.command_path} --help)" if err.ctx else ""
                typer.echo(f"error: {err.format_message()}{where}", err=True)
                code = 2
        except _CLICK_EXCEPTION as err:
            err.show()
            code = err.exit_code
        except typer.Abort:
            typer.echo("Aborted.", err=True)
            code = 1
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    help="Calibrate DEM parameters of granular agricultural materials. Default case: "
         "soybean SN29 (Chen et al. 2024, doi:10.35633/inmateh-74-26).",
    no_args_is_help=True, pretty_exceptions_enable=False, add_completion=False,
    cls=_OneLineErrors,
)
# A pipe gets 120 columns, not 80, so the tables stay one line per row.
console = Console(width=None if sys.stdout.isatty() else 120)


@contextmanager
def _user_errors() -> Iterator[None]:
    try:
        yield
    except DemcalError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=2) from None


def _version(value: bool) -> None:
    if value:
        typer.echo(f"demcal {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """demcal: DEM calibration of granular agricultural materials."""


def _reference(props: MaterialProperties):
    """The stored records to compare with: the built-in material of the same name, if any."""
    if props.name not in available_materials():
        return None, None
    material = load_material(props.name)
    try:
        interaction = load_interaction(props.name, props.wall_material)
    except DemcalError:
        interaction = None
    return material, interaction


def _fmt(value: float | None, digits: int = 4) -> str:
    return "—" if value is None else f"{value:.{digits}g}"


@app.command()
def properties(
    measurements: Annotated[Path | None, typer.Option(
        "--measurements", "-m", help="Bench measurements (TOML or long-form CSV); "
        "default: SN29 as published.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of a table.")]
    = False,
    write_material: Annotated[Path | None, typer.Option(
        "--write-material", help="Write the derived material record (TOML) to this path.")]
    = None,
    spheres: Annotated[int | None, typer.Option(
        "--spheres", help="The record's grain: this many overlapping spheres fitted to the "
        "mean axes (default: one sphere).")] = None,
) -> None:
    """Material properties derived from bench measurements, with repeat statistics."""
    with _user_errors():
        if write_material is not None:
            check_output_file(write_material, "--write-material")
        if spheres is not None and not 1 <= spheres <= MAX_SPHERES:
            raise ConfigError(f"--spheres = {spheres}: allowed 1..{MAX_SPHERES}")
        bench = builtin_measurements() if measurements is None else load_measurements(
            measurements)
        props = derive_properties(bench)
        material, interaction = _reference(props)
        record = (props.to_material(spheres=spheres)
                  if write_material is not None or spheres is not None else None)
        if write_material is not None:
            save_material(record, write_material)
        if as_json:
            _print_properties_json(props, material, interaction, record)
        else:
            _print_properties_table(props, material, interaction, record)
            if write_material is not None:
                console.print(f"material record written to {write_material}")


def _print_properties_json(props, material, interaction, record=None) -> None:
    out = {"material": props.name, "wall_material": props.wall_material,
           "size_distribution": props.size_distribution(), "quantities": {}}
    if record is not None:
        out["grain"] = _grain_json(record)
    for key, s in props.quantities().items():
        d = QUANTITIES[key]
        ref = record_value(key, material, interaction)
        out["quantities"][field_name(key)] = {
            "mean": s.mean * d.factor,
            "std": None if s.std is None else s.std * d.factor,
            "min": s.minimum * d.factor, "max": s.maximum * d.factor, "n": s.n,
            "record": None if ref is None else ref * d.factor,
            "method": d.method,
        }
    typer.echo(json.dumps(out, indent=2))


def _print_properties_table(props, material, interaction, record=None) -> None:
    title = f"{props.display_name or props.name}: properties from bench measurements"
    table = Table(title=title)
    for col, just in (("Quantity", "left"), ("Mean", "right"), ("Std", "right"),
                      ("Range", "right"), ("n", "right"), ("Unit", "left"),
                      ("Record", "right"), ("Method", "left")):
        table.add_column(col, justify=just)
    for key, s in props.quantities().items():
        d = QUANTITIES[key]
        sd = s.scaled(d.factor)
        ref = record_value(key, material, interaction)
        span = "—" if s.n == 1 else f"{_fmt(sd.minimum)} – {_fmt(sd.maximum)}"
        table.add_row(d.label, _fmt(sd.mean), _fmt(sd.std, 2), span, str(s.n), d.unit,
                      _fmt(None if ref is None else ref * d.factor), d.method)
    console.print(table)
    console.print(f"Sizes: {props.size_distribution()}")
    if record is not None:
        console.print(f"Grain: {_grain_words(record)}")
    if material is not None:
        console.print(f"Record: the built-in record {material.name!r}"
                      + (f" and the {interaction.materials[0]}–{interaction.materials[1]} "
                         "pair (calibrated in DEM, not bench values)" if interaction else ""))


@app.command()
def materials(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")]
    = False,
) -> None:
    """The built-in material and contact-pair records."""
    with _user_errors():
        mats = [load_material(n) for n in available_materials()]
        pairs = list(builtin_interactions().values())
        if as_json:
            typer.echo(json.dumps({
                "materials": [{**m.model_dump(mode="json"),
                               **({"grain": _grain_json(m)} if m.particle else {})}
                              for m in mats],
                "interactions": [p.model_dump(mode="json") for p in pairs]}, indent=2))
            return
        t = Table(title="Materials (SI)")
        for col in ("name", "kind", "density kg/m³", "Poisson", "E MPa", "G MPa", "d mm",
                    "grain"):
            t.add_column(col)
        for m in mats:
            d = m.particle.diameter * 1e3 if m.particle else None
            t.add_row(m.name, m.kind, _fmt(m.density), _fmt(m.poisson_ratio),
                      _fmt(m.youngs_modulus / 1e6), _fmt(m.shear_modulus / 1e6), _fmt(d),
                      _grain_words(m) if m.particle else "")
        console.print(t)
        for m in mats:
            if m.particle and m.particle.grain().size > 1:
                console.print(_members_table(m))
        t = Table(title="Contact pairs")
        for col in ("pair", "restitution", "static friction", "rolling friction"):
            t.add_column(col)
        for p in pairs:
            t.add_row(" – ".join(p.materials), _fmt(p.restitution), _fmt(p.static_friction),
                      _fmt(p.rolling_friction))
        console.print(t)


def _grain_words(material) -> str:
    """A material's DEM grain in words: its template and its sizes."""
    p = material.particle
    g = p.grain()
    shape = g.words()
    if g.residuals:
        worst = max(g.residuals, key=lambda k: abs(g.residuals[k]))
        shape += f" (worst misfit {worst} {g.residuals[worst]:+.1%})"
    return f"{shape}; {p.sizes_words()}"


def _grain_json(material) -> dict:
    p = material.particle
    g = p.grain()
    centers, radii, volume = g.scaled(p.diameter)
    return {"how": g.how, "spheres": g.size, "members_mm": [
        [*(c * 1e3).tolist(), float(r) * 1e3] for c, r in zip(centers, radii, strict=True)],
        "volume_mm3": volume * 1e9, "residuals": g.residuals}


def _members_table(material) -> Table:
    p = material.particle
    g = p.grain()
    centers, radii, _ = g.scaled(p.diameter)
    t = Table(title=f"{material.name}: grain members at {p.diameter * 1e3:.3g} mm "
                    "(principal frame; mm)")
    for col in ("member", "x", "y", "z", "radius"):
        t.add_column(col, justify="right")
    for k, (c, r) in enumerate(zip(centers, radii, strict=True)):
        t.add_row(str(k + 1), *(_fmt(v * 1e3) for v in c), _fmt(r * 1e3))
    return t


# ---------------------------------------------------------------- experiments

# The headline value of each experiment, for the table.
_HEADLINE = {"drop": ("rebound_height_mm", "restitution"), "slide": ("slide_angle_deg",),
             "roll": ("roll_angle_deg",), "repose": ("repose_angle_deg",
                                                     "repose_angle_std_deg",
                                                     "repose_angle_azimuthal_deg", "n_filled")}


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def experiment(
    ctx: typer.Context,
    name: Annotated[str, typer.Argument(help="drop, slide, roll or repose.")],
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

    with _user_errors():
        if name not in EXPERIMENTS:
            raise ConfigError(f"experiment {name!r}: unknown (allowed: "
                              f"{', '.join(EXPERIMENTS)})")
        cls = EXPERIMENTS[name]
        params, config = _experiment_options(ctx.args, cls)
        _in_range("--replicates", replicates, 1, MAX_REPLICATES)
        _in_range("--seed", seed, 0, MAX_SEED)
        _in_range("--vtk-every", vtk_every, 1, 10**9, "steps")
        test = cls(config)
        if vtk is not None and not test.engine.observers:
            raise ConfigError("--vtk: snapshots are of the built-in engine; with --engine "
                              "liggghts, use --pile-csv for the final pile")
        if pile_csv is not None and name != "repose":
            raise ConfigError(f"--pile-csv: only the repose test leaves a pile; {name} has "
                              "none to write")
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
MAX_SEED = 2**63 - 1  # numpy's SeedSequence takes any integer >= 0; this keeps it in int64


def _in_range(option: str, value: int | float, low: float, high: float,
              unit: str = "") -> None:
    """Refuse an option's value outside [low, high] (or a float that is not finite)."""
    if not (math.isfinite(value) and low <= value <= high):
        raise ConfigError(f"{option} {value}: must be a number from {low:g} to "
                          f"{high:g}{' ' + unit if unit else ''}")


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


COMPILING = ("compiling the DEM engine for this machine: once per demcal version, up to a "
             "minute; later runs load it from numba's cache (demcal engine warm-up does it "
             "ahead)")


@contextmanager
def _compile_notice(say, status=None):
    """While the engine's kernels compile: ``COMPILING`` said once (``say``), and
    ``status(text)`` (a spinner's line) told when a compile begins and ends."""
    from demcal.engine.jit import COMPILE

    said = False

    def herald(starting: bool) -> None:
        nonlocal said
        if starting and not said:
            said = True
            say(COMPILING)
        if status is not None:
            status(f"compiling the engine ({COMPILE.seconds:.0f} s so far)" if starting
                   else "running")

    COMPILE.heralds.append(herald)
    try:
        yield
    finally:
        COMPILE.heralds.remove(herald)


@contextmanager
def _progress(show: bool):
    """An observer factory: a spinner with the simulated time of the running replicate,
    and the compile notice."""
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    err = Console(stderr=True)
    if not show:
        with _compile_notice(lambda text: err.print(text, highlight=False)):
            yield lambda label: (10_000, lambda sim: None)
        return
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                  console=err, transient=True) as bar:
        task = bar.add_task("starting")

        def watch(label):
            return 2_000, lambda sim: bar.update(task, description=f"{label}: simulated "
                                                 f"{sim.time:.2f} s, {sim.state.n} particles")
        with _compile_notice(lambda text: bar.console.print(text, highlight=False),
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
        t.add_row(str(r.seed), *(_fmt(r.values[h]) for h in heads), str(r.n_particles),
                  f"{r.steps:,}", f"{r.simulated_time_s:.2f}", f"{r.wall_time_s:.1f}")
    console.print(t)
    if name == "repose":
        for r in results:
            by = ", ".join(f"{k} {v:.2f}" for k, v in r.values["repose_angle_by_direction_deg"]
                           .items())
            console.print(f"seed {r.seed}: by direction (deg) {by}")
    if len(results) > 1:
        main = Summary.of([r.values[heads[0]] for r in results])
        console.print(f"{heads[0]}: mean {main.mean:.4g}, std {main.std:.3g} over {main.n} "
                      "replicates")
    compiled = sum(r.compile_time_s for r in results)
    if compiled > 0:
        from demcal.engine.jit import cache_folder

        console.print(f"compiled the engine in {compiled:.1f} s (not in 'wall s'); cached in "
                      f"{cache_folder()}", highlight=False)


# ---------------------------------------------------------------- design of experiments

doe_app = typer.Typer(help="Designs of experiments and response-surface analysis.",
                      no_args_is_help=True)
app.add_typer(doe_app, name="doe")
@doe_app.command("design")
def doe_design(
    kind: Annotated[str, typer.Argument(help=", ".join(DESIGNS))],
    factor: Annotated[list[str], typer.Option("--factor", help="NAME=LOW:HIGH, the actual "
                                              "values at coded -1/+1; repeat per factor.")],
    center: Annotated[int, typer.Option(help="Centre points (ccd, box-behnken, factorial).")]
    = 6,
    alpha: Annotated[float | None, typer.Option(help="CCD axial distance (default: "
                                                "rotatable).")] = None,
    generator: Annotated[str, typer.Option(help="Fractional factorial generator, e.g. "
                                           "'a b c ab'.")] = "",
    levels: Annotated[int, typer.Option(help="Steepest-ascent levels.")] = 7,
    samples: Annotated[int, typer.Option(help="Latin-hypercube runs.")] = 10,
    blocks: Annotated[bool, typer.Option(help="CCD in two blocks.")] = False,
    augment: Annotated[bool, typer.Option(help="factorial / fractional: add 2k axial points "
                                          "(at --alpha, default rotatable) and --center "
                                          "centre points as a second block, a central "
                                          "composite design.")] = False,
    seed: Annotated[int | None, typer.Option(help="Randomise the run order (and seed the "
                                             "Latin hypercube).")] = None,
    out: Annotated[Path | None, typer.Option(help="Write the design as CSV.")] = None,
) -> None:
    """Print (and write) a design in actual and coded units."""
    from demcal.doe import designs as dz

    with _user_errors():
        fs = dz.parse_factors(factor)
        _in_range("--center", center, 0, dz.MAX_CENTER)
        _in_range("--levels", levels, 2, dz.MAX_RUNS)
        _in_range("--samples", samples, 2, dz.MAX_RUNS)
        if alpha is not None:
            _in_range("--alpha", alpha, 1e-3, 100)
        if seed is not None:
            _in_range("--seed", seed, 0, MAX_SEED)
        if out is not None:
            check_output_file(out, "--out")
        d = dz.make_design(kind, fs, center, alpha, blocks, generator, levels, samples,
                           seed or 0, augment)
        if seed is not None:
            d = d.randomized(seed)
        if out is not None:
            d.to_csv(out)
        t = Table(title=f"{d.kind}: {d.runs} runs")
        for col in ("std", "run", *(["block"] if d.blocks is not None else []), *d.names,
                    *(f"{n} coded" for n in d.names)):
            t.add_column(col, justify="right")
        actual = d.actual
        for run, std in enumerate(d.order, start=1):
            block = [str(d.blocks[std])] if d.blocks is not None else []
            t.add_row(str(std + 1), str(run), *block, *(f"{v:.4g}" for v in actual[std]),
                      *(f"{v:.4g}" for v in d.coded[std]))
        console.print(t)
        if out is not None:
            console.print(f"design written to {out}")


@doe_app.command("analyze")
def doe_analyze(
    runs: Annotated[Path, typer.Argument(help="CSV: a column per factor (actual units) and "
                                         "the response.")],
    response: Annotated[str, typer.Option(help="The response column.")],
    model: Annotated[str, typer.Option(help="linear, 2fi or quadratic.")] = "quadratic",
    block: Annotated[str | None, typer.Option(help="The block column.")] = None,
    factor: Annotated[list[str] | None, typer.Option(
        "--factor", help="NAME=LOW:HIGH: a factor's -1/+1 levels (default: every other "
        "column, centred on its range's midpoint, +-1 at its extremes).")] = None,
    reduce: Annotated[bool, typer.Option(help="Backward elimination (p > 0.1), keeping "
                                         "hierarchy.")] = False,
    lack_of_fit: Annotated[bool, typer.Option("--lack-of-fit", help="Require the lack-of-fit "
                                              "test (an error without replicated runs).")]
    = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Fit a response surface and print its ANOVA as Design-Expert does."""
    from demcal.doe.designs import Design, factors_of_columns, parse_factors
    from demcal.io.tables import read_csv_columns
    from demcal.rsm.model import fit_response_surface, reduce_model

    with _user_errors():
        try:
            cols = read_csv_columns(runs, text={block} if block else set())
        except ConfigError as err:
            if block is None and "is not a finite number" in str(err):
                raise ConfigError(f"{err} (a column of block labels? name it with "
                                  "--block)") from None
            raise
        for name in [response, *([block] if block else [])]:
            if name not in cols:
                raise ConfigError(f"{runs}: no column {name!r} (columns: {', '.join(cols)})")
        skip = {response, block, "std", "run"}
        fs = parse_factors(factor) if factor else factors_of_columns(cols, skip)
        for f in fs:
            if f.name not in cols:
                raise ConfigError(f"{runs}: no column {f.name!r} for --factor")
        coded = np.column_stack([f.code(cols[f.name]) for f in fs])
        design = Design("analyzed", tuple(fs), coded, cols[block] if block else None)
        surface = fit_response_surface(design, cols[response], model=model,
                                       lack_of_fit=True if lack_of_fit else None)
        if reduce:
            surface = reduce_model(surface, design)
        if as_json:
            fit = {k: v if math.isfinite(v) else None for k, v in surface.anova.fit.items()}
            typer.echo(json.dumps({"anova": surface.anova.to_records(), "fit": fit,
                                   "notes": list(surface.anova.notes),
                                   "coefficients_coded": surface.coefficients_coded(),
                                   "coefficients_actual": surface.coefficients_actual(),
                                   "equation_actual": surface.equation()}, indent=2))
            return
        t = Table(title=f"ANOVA for the {model} model of {response}"
                  f"{' (reduced)' if reduce else ''}")
        for col in ("Source", "Sum of Squares", "df", "Mean Square", "F-value", "p-value", ""):
            t.add_column(col, justify="left" if col == "Source" else "right")
        for r in surface.anova.rows:
            t.add_row(r.source, f"{r.sum_sq:.4g}", str(r.df), _fmt(r.mean_sq),
                      _fmt(r.F), "" if r.p is None else ("< 0.0001" if r.p < 1e-4 else
                                                         f"{r.p:.4f}"), r.mark)
        console.print(t)
        f = surface.anova.fit
        console.print(f"Std. Dev. {f['std_dev']:.4g}   Mean {f['mean']:.4g}   C.V. % "
                      f"{f['cv_percent']:.2f}   R² {f['r2']:.4f}   Adjusted R² "
                      f"{f['r2_adj']:.4f}   Predicted R² {f['r2_pred']:.4f}   Adeq Precision "
                      f"{f['adeq_precision']:.3f}   PRESS {f['press']:.4g}")
        for note in surface.anova.notes:
            console.print(note)
        console.print("coded:  " + surface.equation(actual=False))
        console.print("actual: " + surface.equation())


# ---------------------------------------------------------------- the campaign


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

    with _user_errors():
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
            _in_range("--workers", workers, 1, MAX_WORKERS)
        if dask_timeout_s is not None:
            _in_range("--dask-timeout-s", dask_timeout_s, 0.1, 3600, "s")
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
                with _stage_bars() as (progress, say), _compile_notice(say):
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
        t.add_row(label, _fmt(v.restitution), _fmt(v.static_friction),
                  _fmt(v.rolling_friction))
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

    with _user_errors():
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

    with _user_errors():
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
def measure(
    photos: Annotated[list[Path], typer.Argument(help="Side photos of the bench pile (front, "
                                                 "side, ...).")],
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the photos with their "
                                              "outline and flank lines to this PNG.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="JSON: one object per photo, the "
                                          "mean and spread.")] = False,
    threshold: Annotated[float | None, typer.Option(help="Gray level (0-1) separating pile "
                                                    "and background; default Otsu.")] = None,
    pile: Annotated[str, typer.Option(help="auto, darker or lighter than the "
                                      "background.")] = "auto",
    band: Annotated[str, typer.Option(help="Heights fitted, as fractions of the pile "
                                      "height: LOW:HIGH.")] = "0.2:0.8",
    horizontal: Annotated[str | None, typer.Option(
        help="Two pixel points on the plate's edge, X0,Y0,X1,Y1: corrects the camera "
        "roll.")] = None,
    mm_per_px: Annotated[float | None, typer.Option(help="Pixel scale, for the pile's "
                                                    "height and width in mm.")] = None,
) -> None:
    """The repose angle from photos, as the paper measures its piles: one line per photo,
    then the mean and spread over the photos (the paper averages front and side views)."""
    from demcal.imaging import PhotoError, diagnostic_figure, measure_repose_photo

    with _user_errors():
        lo_hi = _numbers(band, ":", 2, "--band")
        edge = None if horizontal is None else _numbers(horizontal, ",", 4, "--horizontal")
        edge = None if edge is None else (edge[:2], edge[2:])
        if pile not in ("auto", "darker", "lighter"):
            raise ConfigError(f"--pile {pile!r}: allowed auto, darker, lighter")
        if threshold is not None and not 0.0 < threshold < 1.0:
            raise ConfigError(f"--threshold {threshold}: must be in (0, 1) (gray levels)")
        if mm_per_px is not None and not (math.isfinite(mm_per_px) and mm_per_px > 0):
            raise ConfigError(f"--mm-per-px {mm_per_px}: must be a finite number > 0")
        if edge is not None and edge[0] == edge[1]:
            raise ConfigError(f"--horizontal {horizontal}: the two points must differ")
        if not 0.0 <= lo_hi[0] < lo_hi[1] <= 1.0:
            raise ConfigError(f"--band {band}: need 0 <= LOW < HIGH <= 1")
        if plot is not None:
            check_output_file(plot, "--plot")
    rows, measured = [], []
    for path in photos:
        try:
            r = measure_repose_photo(path, threshold=threshold, pile=pile, band=tuple(lo_hi),
                                     horizontal=edge, mm_per_px=mm_per_px)
        except PhotoError as err:
            rows.append({"file": str(path), "error": str(err)})
            continue
        measured.append((path, r))
        row = {"file": str(path), "left_deg": r.left_deg, "right_deg": r.right_deg,
               "angle_deg": r.angle_deg, "roll_deg": r.roll_deg}
        if mm_per_px is not None:
            row.update(height_mm=r.height_mm, base_width_mm=r.base_width_mm)
        rows.append(row)
    angles = [r.angle_deg for _, r in measured]
    stats = Summary.of(angles) if angles else None
    summary = {"n": len(angles), "mean_deg": stats.mean if stats else None,
               "std_deg": stats.std if stats else None}
    if plot is not None and measured:
        with _user_errors():
            try:
                _photo_figure(measured, diagnostic_figure).savefig(plot, dpi=100)
            except OSError as err:
                raise ConfigError(f"--plot {plot}: cannot write ({err.strerror})") from None
    if as_json:
        typer.echo(json.dumps({"photos": rows, **summary}, indent=2))
    else:
        for row in rows:
            if "error" in row:
                where = "" if row["error"].startswith(row["file"]) else f"{row['file']}: "
                typer.echo(f"error: {where}{row['error']}", err=True)
            else:
                typer.echo(f"{row['file']}: left {row['left_deg']:.2f}, right "
                           f"{row['right_deg']:.2f}, angle {row['angle_deg']:.2f} deg")
        if angles:
            spread = "" if summary["std_deg"] is None else f" ± {summary['std_deg']:.2f}"
            typer.echo(f"mean {summary['mean_deg']:.2f}{spread} deg over {len(angles)} "
                       f"photo{'s' if len(angles) > 1 else ''}")
    if len(measured) < len(photos):
        raise typer.Exit(code=2)


def _numbers(text: str, sep: str, count: int, option: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(sep)]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{option} {text!r}: expected {count} finite numbers separated by "
                          f"'{sep}'")
    return values


def _photo_figure(measured, draw):
    """The photos' diagnostic panels side by side (one figure)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0 * min(len(measured), 3), 4.5 * -(-len(measured) // 3)),
                 layout="constrained")
    axes = fig.subplots(-(-len(measured) // 3), min(len(measured), 3), squeeze=False).ravel()
    for ax, (path, r) in zip(axes, measured, strict=False):
        draw(path, r, path.name, ax=ax)  # draw reads the photo
    for ax in axes[len(measured):]:
        ax.set_axis_off()
    return fig


@app.command()
def status(outdir: Annotated[Path, typer.Argument(help="A campaign's output folder.")]) -> None:
    """Stages, progress and failures of a campaign."""
    with _user_errors():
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
    with _user_errors():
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


# ---------------------------------------------------------------- the engine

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

    with _user_errors():
        laws = list(laws_for("builtin")) if law and "all" in law else law or ["standard"]
        kinds = list(KINDS) if kind and "all" in kind else kind or list(BENCH_KINDS)
        most = numba.config.NUMBA_NUM_THREADS
        if threads is not None:
            _in_range("--threads", threads, 1, most)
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


def _open_store(outdir: Path):
    """A campaign folder's run store, for reading."""
    from demcal.calibration import RunStore

    if outdir.exists() and not outdir.is_dir():
        raise ConfigError(f"{outdir}: not a folder, expected a campaign's output folder")
    if not (outdir / "runs.sqlite").exists():
        raise ConfigError(f"{outdir}: no runs.sqlite (not a campaign folder)")
    return RunStore(outdir / "runs.sqlite")


def main() -> None:
    """Console-script entry point."""
    app(prog_name="demcal")


if __name__ == "__main__":
    sys.exit(main())
