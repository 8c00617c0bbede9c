"""``demcal properties`` and ``demcal materials``: bench measurements to material
properties, and the built-in records."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from demcal.cli.common import (
    app,
    console,
    fmt,
    user_errors,
)
from demcal.errors import ConfigError, DemcalError
from demcal.files import check_output_file
from demcal.io.display import QUANTITIES, field_name, record_value
from demcal.materials import (
    MaterialProperties,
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
    with user_errors():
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
        span = "—" if s.n == 1 else f"{fmt(sd.minimum)} – {fmt(sd.maximum)}"
        table.add_row(d.label, fmt(sd.mean), fmt(sd.std, 2), span, str(s.n), d.unit,
                      fmt(None if ref is None else ref * d.factor), d.method)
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
    with user_errors():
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
            t.add_row(m.name, m.kind, fmt(m.density), fmt(m.poisson_ratio),
                      fmt(m.youngs_modulus / 1e6), fmt(m.shear_modulus / 1e6), fmt(d),
                      _grain_words(m) if m.particle else "")
        console.print(t)
        for m in mats:
            if m.particle and m.particle.grain().size > 1:
                console.print(_members_table(m))
        t = Table(title="Contact pairs")
        for col in ("pair", "restitution", "static friction", "rolling friction"):
            t.add_column(col)
        for p in pairs:
            t.add_row(" – ".join(p.materials), fmt(p.restitution), fmt(p.static_friction),
                      fmt(p.rolling_friction))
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
        t.add_row(str(k + 1), *(fmt(v * 1e3) for v in c), fmt(r * 1e3))
    return t
