"""``demcal measure PHOTO...``: the repose angle of bench photos."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from demcal.cli.common import (
    app,
    user_errors,
)
from demcal.errors import ConfigError
from demcal.files import check_figure_format, check_output_file
from demcal.materials import (
    Summary,
)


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
    from demcal.imaging.photo import horizon_roll

    with user_errors():
        lo_hi = _numbers(band, ":", 2, "--band")
        edge = None if horizontal is None else _numbers(horizontal, ",", 4, "--horizontal")
        edge = None if edge is None else (edge[:2], edge[2:])
        if pile not in ("auto", "darker", "lighter"):
            raise ConfigError(f"--pile {pile!r}: allowed auto, darker, lighter")
        if threshold is not None and not 0.0 < threshold < 1.0:
            raise ConfigError(f"--threshold {threshold}: must be in (0, 1) (gray levels)")
        if mm_per_px is not None and not (math.isfinite(mm_per_px) and mm_per_px > 0):
            raise ConfigError(f"--mm-per-px {mm_per_px}: must be a finite number > 0")
        if edge is not None:
            try:
                horizon_roll(edge)
            except PhotoError as err:
                raise ConfigError(f"--horizontal {horizontal}: "
                                  f"{str(err).split(': ', 1)[1]}") from None
        if not 0.0 <= lo_hi[0] < lo_hi[1] <= 1.0:
            raise ConfigError(f"--band {band}: need 0 <= LOW < HIGH <= 1")
        if plot is not None:
            check_output_file(plot, "--plot")
            check_figure_format(plot, "--plot")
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
        with user_errors():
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
