"""``demcal doe design`` and ``demcal doe analyze``: designs of experiments and their
response-surface analysis."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from demcal.cli.common import (
    MAX_SEED,
    app,
    console,
    fmt,
    in_range,
    user_errors,
)
from demcal.doe.designs import DESIGNS
from demcal.errors import ConfigError
from demcal.files import check_output_file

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

    with user_errors():
        fs = dz.parse_factors(factor)
        in_range("--center", center, 0, dz.MAX_CENTER)
        in_range("--levels", levels, 2, dz.MAX_RUNS)
        in_range("--samples", samples, 2, dz.MAX_RUNS)
        if alpha is not None:
            in_range("--alpha", alpha, 1e-3, 100)
        if seed is not None:
            in_range("--seed", seed, 0, MAX_SEED)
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

    with user_errors():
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
            t.add_row(r.source, f"{r.sum_sq:.4g}", str(r.df), fmt(r.mean_sq),
                      fmt(r.F), "" if r.p is None else ("< 0.0001" if r.p < 1e-4 else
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
