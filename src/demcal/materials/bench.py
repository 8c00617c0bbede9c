"""Bench measurements as recorded (units in field names) and their reduction to properties.

``BenchMeasurements`` mirrors a lab sheet: each test is an optional table of repeated raw
readings, or of results a testing machine already computed (``density_kg_m3``,
``poisson_ratio``, ``youngs_modulus_mpa``, ...). ``derive_properties`` turns it into
``MaterialProperties``: a ``Summary`` (SI) per quantity, and from there a ``Material`` record.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from demcal import units
from demcal.errors import ConfigError, config_error_from_validation
from demcal.io.tables import read_long_csv, read_toml
from demcal.materials import asae
from demcal.materials import properties as eq
from demcal.materials.records import Material, ParticleShape, Source, Template, data_dir
from demcal.materials.stats import Summary


def _as_list(value: Any) -> Any:
    return [value] if isinstance(value, int | float) and not isinstance(value, bool) else value


def _as_scalar(value: Any) -> Any:
    return value[0] if isinstance(value, list) and len(value) == 1 else value


PositiveList = Annotated[
    list[Annotated[float, Field(gt=0, allow_inf_nan=False)]],
    BeforeValidator(_as_list), Field(min_length=1),
]
AngleList = Annotated[
    list[Annotated[float, Field(ge=0, lt=90, allow_inf_nan=False)]],
    BeforeValidator(_as_list), Field(min_length=1),
]
PercentList = Annotated[
    list[Annotated[float, Field(ge=0, lt=100, allow_inf_nan=False)]],
    BeforeValidator(_as_list), Field(min_length=1),
]
PoissonList = Annotated[
    list[Annotated[float, Field(ge=0, le=0.5, allow_inf_nan=False)]],
    BeforeValidator(_as_list), Field(min_length=1),
]
PositiveScalar = Annotated[float, BeforeValidator(_as_scalar), Field(gt=0, allow_inf_nan=False)]


class _Test(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    def _same_length(self, *names: str) -> None:
        lengths = {n: len(getattr(self, n)) for n in names if getattr(self, n) is not None}
        if len(set(lengths.values())) > 1:
            raise ValueError("repeated readings must pair up, one per specimen; got "
                             + ", ".join(f"{n}: {k} values" for n, k in lengths.items()))

    def _one_form(self, direct: str, raw: tuple[str, ...]) -> None:
        given = [n for n in raw if getattr(self, n) is not None]
        if getattr(self, direct) is not None:
            if given:
                raise ValueError(f"give either {direct} or the raw readings {raw}, not both")
        elif len(given) != len(raw):
            missing = [n for n in raw if n not in given]
            raise ValueError(f"give {direct}, or all of the raw readings {raw} "
                             f"(missing: {', '.join(missing)})")
        self._same_length(*given)


class AxesTest(_Test):
    """Triaxial dimensions of each grain (caliper); length is the longest axis."""

    length_mm: PositiveList
    width_mm: PositiveList
    thickness_mm: PositiveList

    @model_validator(mode="after")
    def _check(self) -> AxesTest:
        self._same_length("length_mm", "width_mm", "thickness_mm")
        for i, (ell, w, t) in enumerate(zip(self.length_mm, self.width_mm, self.thickness_mm,
                                            strict=True)):
            if ell < w or ell < t:
                raise ValueError(f"grain {i}: length_mm {ell} must be the longest axis "
                                 f"(width_mm {w}, thickness_mm {t}); sphericity divides by it")
        return self


class HundredGrainTest(_Test):
    """Weighings of samples of ``grain_count`` grains."""

    mass_g: PositiveList
    grain_count: Annotated[int, BeforeValidator(_as_scalar), Field(gt=0)] = 100


class DensityTest(_Test):
    """True density by water displacement: sample mass M, water V1, water + sample V2."""

    density_kg_m3: PositiveList | None = None
    sample_mass_g: PositiveList | None = None
    water_volume_ml: PositiveList | None = None
    combined_volume_ml: PositiveList | None = None

    @model_validator(mode="after")
    def _check(self) -> DensityTest:
        self._one_form("density_kg_m3",
                       ("sample_mass_g", "water_volume_ml", "combined_volume_ml"))
        return self


class BulkDensityTest(_Test):
    """Bulk density: mass of grain that loosely fills a container of known volume."""

    mass_g: PositiveList
    container_volume_ml: PositiveList

    @model_validator(mode="after")
    def _check(self) -> BulkDensityTest:
        self._same_length("mass_g", "container_volume_ml")
        return self


class MoistureTest(_Test):
    """Moisture by drying: masses before (M1) and after (M2)."""

    moisture_wet_basis_percent: PercentList | None = None
    wet_mass_g: PositiveList | None = None
    dry_mass_g: PositiveList | None = None

    @model_validator(mode="after")
    def _check(self) -> MoistureTest:
        self._one_form("moisture_wet_basis_percent", ("wet_mass_g", "dry_mass_g"))
        return self


class PoissonTest(_Test):
    """Uniaxial compression along the thickness: dimensions before and after."""

    poisson_ratio: PoissonList | None = None
    length_before_mm: PositiveList | None = None
    length_after_mm: PositiveList | None = None
    thickness_before_mm: PositiveList | None = None
    thickness_after_mm: PositiveList | None = None

    @model_validator(mode="after")
    def _check(self) -> PoissonTest:
        self._one_form("poisson_ratio", ("length_before_mm", "length_after_mm",
                                         "thickness_before_mm", "thickness_after_mm"))
        return self


class ModulusTest(_Test):
    """ASAE S368.4 compression between parallel plates along the thickness.

    Per specimen: load ``force_n`` at total deformation ``deformation_mm`` within the elastic
    range, and its axes (default: the mean axes of the [axes] test). The Poisson's ratio is
    ``poisson_ratio`` if given, else the mean of the [poisson] test (as the paper does).
    """

    youngs_modulus_mpa: PositiveList | None = None
    force_n: PositiveList | None = None
    deformation_mm: PositiveList | None = None
    length_mm: PositiveList | None = None
    width_mm: PositiveList | None = None
    thickness_mm: PositiveList | None = None
    poisson_ratio: Annotated[float, BeforeValidator(_as_scalar), Field(ge=0, le=0.5)] | None = None

    @model_validator(mode="after")
    def _check(self) -> ModulusTest:
        self._one_form("youngs_modulus_mpa", ("force_n", "deformation_mm"))
        axes = [self.length_mm, self.width_mm, self.thickness_mm]
        if any(a is not None for a in axes) and any(a is None for a in axes):
            raise ValueError("give all of length_mm, width_mm, thickness_mm per specimen, "
                             "or none (then the [axes] means are used)")
        self._same_length("force_n", "deformation_mm", "length_mm", "width_mm", "thickness_mm")
        return self


class DropTest(_Test):
    """Free drop on the wall plate: release height H and maximum rebound heights."""

    release_height_mm: PositiveScalar = 250.0
    rebound_height_mm: PositiveList

    @model_validator(mode="after")
    def _check(self) -> DropTest:
        high = [h for h in self.rebound_height_mm if h > self.release_height_mm]
        if high:
            raise ValueError(f"rebound_height_mm {high} exceed the release height "
                             f"{self.release_height_mm} mm")
        return self


class AngleTest(_Test):
    """Onset angles read on a tilting plate (slide of a glued grain plate, or roll of one)."""

    angle_deg: AngleList


class DischargeBench(_Test):
    """Orifice discharge: each repeat's mass flow rate (``rate_g_s``, a scale logging the
    mass), or a discharged mass and its stopwatch time (``mass_g``, ``time_s``), with the
    set-up the simulation must match."""

    rate_g_s: PositiveList | None = None
    mass_g: PositiveList | None = None
    time_s: PositiveList | None = None
    container: Literal["flat", "hopper"] = "flat"
    silo_diameter_mm: PositiveScalar
    orifice_diameter_mm: PositiveScalar
    fill_height_mm: PositiveScalar
    hopper_half_angle_deg: Annotated[float, BeforeValidator(_as_scalar),
                                     Field(gt=0, lt=80)] | None = None

    @model_validator(mode="after")
    def _check(self) -> DischargeBench:
        self._one_form("rate_g_s", ("mass_g", "time_s"))
        if self.orifice_diameter_mm >= self.silo_diameter_mm:
            raise ValueError(f"orifice_diameter_mm {self.orifice_diameter_mm} must be below "
                             f"silo_diameter_mm {self.silo_diameter_mm}")
        if (self.container == "hopper") != (self.hopper_half_angle_deg is not None):
            raise ValueError("hopper_half_angle_deg is the hopper's: give it with container "
                             "= \"hopper\" and only then")
        return self


class CollisionBench(_Test):
    """Two grains as pendulums, one released to strike the other at rest: each repeat's
    restitution read from video (``restitution``), or the swings: threads of ``length_mm``,
    the striker released at ``release_angle_deg``, the target's swing after
    (``target_swing_deg``) and the striker's (``striker_swing_deg``, negative when it
    swings back). e = (v_target - v_striker) / v_release, v = sqrt(2 g L (1 - cos angle))
    with the sign of the swing."""

    restitution: Annotated[list[Annotated[float, Field(ge=-1, le=1, allow_inf_nan=False)]],
                           BeforeValidator(_as_list), Field(min_length=1)] | None = None
    length_mm: PositiveScalar | None = None
    release_angle_deg: PositiveScalar | None = None
    target_swing_deg: AngleList | None = None
    striker_swing_deg: Annotated[
        list[Annotated[float, Field(gt=-90, lt=90, allow_inf_nan=False)]],
        BeforeValidator(_as_list), Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _check(self) -> CollisionBench:
        raw = ("length_mm", "release_angle_deg", "target_swing_deg", "striker_swing_deg")
        given = [n for n in raw if getattr(self, n) is not None]
        if self.restitution is not None and given:
            raise ValueError(f"give either restitution or the swings {raw}, not both")
        if self.restitution is None and len(given) != len(raw):
            raise ValueError(f"give restitution, or all of the swings {raw} (missing: "
                             f"{', '.join(n for n in raw if n not in given)})")
        self._same_length("target_swing_deg", "striker_swing_deg")
        if self.release_angle_deg is not None and self.release_angle_deg >= 90:
            raise ValueError(f"release_angle_deg {self.release_angle_deg}: must be below 90")
        return self

    def impact_speed_m_s(self) -> float | None:
        """The striker's speed at impact, from the release (None: not given)."""
        if self.length_mm is None:
            return None
        return float(_swing_speed(self.length_mm * units.MM,
                                  np.radians(self.release_angle_deg)))


def _swing_speed(length: float, angle) -> np.ndarray:
    """A pendulum's speed at the bottom of a swing reaching ``angle`` [rad] (signed)."""
    angle = np.asarray(angle, dtype=float)
    return np.sign(angle) * np.sqrt(2.0 * 9.80665 * length * (1.0 - np.cos(angle)))


class BenchMeasurements(BaseModel):
    """Every bench test of one material; each table optional."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: Annotated[str, Field(pattern=r"^[a-z0-9_]+$")] = "my_material"
    display_name: str | None = None
    wall_material: str = "acrylic"
    axes: AxesTest | None = None
    hundred_grain: HundredGrainTest | None = None
    density: DensityTest | None = None
    bulk_density: BulkDensityTest | None = None
    moisture: MoistureTest | None = None
    poisson: PoissonTest | None = None
    modulus: ModulusTest | None = None
    drop: DropTest | None = None
    slide: AngleTest | None = None
    roll: AngleTest | None = None
    repose: AngleTest | None = None  # cylinder-lift angle of repose on the plate
    discharge: DischargeBench | None = None
    collision: CollisionBench | None = None  # particle-particle, as pendulums
    source: Source | None = None

    def setup(self) -> dict[str, dict[str, Any]]:
        """The set-up of each bench test that the simulated test must match, as the
        experiment's config keys: the silo and orifice of a discharge, the impact speed of
        the pendulums' release."""
        out: dict[str, dict[str, Any]] = {}
        if self.discharge is not None:
            d = self.discharge
            out["discharge"] = {"container": d.container,
                                "silo_diameter_mm": d.silo_diameter_mm,
                                "orifice_diameter_mm": d.orifice_diameter_mm,
                                "fill_height_mm": d.fill_height_mm,
                                **({} if d.hopper_half_angle_deg is None else
                                   {"hopper_half_angle_deg": d.hopper_half_angle_deg})}
        if self.collision is not None and self.collision.impact_speed_m_s() is not None:
            out["collision"] = {"impact_speed_m_s": self.collision.impact_speed_m_s()}
        return out


TEXT_FIELDS = frozenset({"name", "display_name", "wall_material", "citation", "doi", "notes"})


def load_measurements(path: str | Path) -> BenchMeasurements:
    """Read bench measurements from TOML, or from long-form CSV (``section,field,value``).

    In CSV, the top-level fields (``name``, ``display_name``, ``wall_material``) go in
    section ``material``.
    """
    path = Path(path)
    if path.suffix.lower() == ".csv":
        raw = read_long_csv(path, TEXT_FIELDS)
        raw.update(raw.pop("material", {}))
    elif path.suffix.lower() == ".toml":
        raw = read_toml(path)
    else:
        raise ConfigError(f"{path}: unknown measurement file type {path.suffix!r} "
                          "(allowed: .toml, .csv)")
    return parse_measurements(raw, str(path))


def parse_measurements(raw: dict[str, Any], source: str) -> BenchMeasurements:
    """Validate a measurement mapping; errors name the section, field and value."""
    try:
        bench = BenchMeasurements.model_validate(raw)
    except ValidationError as exc:
        raise config_error_from_validation(exc, source) from None
    tests = [name for name in BenchMeasurements.model_fields
             if name not in ("name", "display_name", "wall_material", "source")]
    if not any(getattr(bench, name) is not None for name in tests):
        raise ConfigError(f"{source}: holds no measurements; give at least one bench test "
                          f"table ({', '.join(tests)})")
    return bench


def builtin_measurements(name: str = "soybean_sn29") -> BenchMeasurements:
    """The bench data shipped for a built-in material (for SN29: the paper's published means)."""
    known = sorted(p.stem for p in (data_dir() / "bench").glob("*.toml"))
    if name not in known:
        raise ConfigError(f"no built-in bench measurements for {name!r} (there are for: "
                          f"{', '.join(known)}); give a measurements file")
    path = data_dir() / "bench" / f"{name}.toml"
    return parse_measurements(read_toml(path), f"built-in bench data {name!r}")


@dataclass(frozen=True)
class MaterialProperties:
    """Properties derived from bench measurements, each a ``Summary`` in SI (None if untested)."""

    name: str
    display_name: str | None
    wall_material: str
    length: Summary | None = None
    width: Summary | None = None
    thickness: Summary | None = None
    equivalent_diameter: Summary | None = None
    sphericity: Summary | None = None
    hundred_grain_mass: Summary | None = None
    true_density: Summary | None = None
    bulk_density: Summary | None = None
    porosity: Summary | None = None
    mass_equivalent_diameter: Summary | None = None
    sphere_mass: Summary | None = None
    moisture_wet_basis: Summary | None = None
    moisture_dry_basis: Summary | None = None
    poisson_ratio: Summary | None = None
    youngs_modulus: Summary | None = None
    shear_modulus: Summary | None = None
    rebound_height: Summary | None = None
    restitution: Summary | None = None
    slide_angle: Summary | None = None
    static_friction: Summary | None = None
    roll_angle: Summary | None = None
    rolling_friction: Summary | None = None
    repose_angle: Summary | None = None
    discharge_rate: Summary | None = None
    particle_restitution: Summary | None = None
    source: Source | None = None
    equivalent_diameters: tuple[float, ...] | None = None  # per grain, when measured so

    def size_distribution(self) -> str:
        """How the grains' sizes are drawn from these measurements, in words."""
        d = self.equivalent_diameter
        if d is None:
            return "no axes measured"
        if self.equivalent_diameters:
            return (f"measured: the {d.n} grains' equal-volume diameters, drawn with "
                    f"replacement ({d.mean * 1e3:.3g} ± {d.std * 1e3:.2g} mm, "
                    f"{d.minimum * 1e3:.3g} to {d.maximum * 1e3:.3g})")
        return f"one size: {d.mean * 1e3:.3g} mm (means only; no spread measured)"

    def quantities(self) -> dict[str, Summary]:
        """The derived quantities that were measured, in a stable order."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if isinstance(getattr(self, f.name), Summary)}

    def to_material(self, diameter_std: bool = True, spheres: int | None = None) -> Material:
        """A particle ``Material`` record: grains of the mean equivalent diameter, their
        sizes the measured ones when each grain was measured (``diameters``), their shape a
        sphere, or ``spheres`` overlapping spheres fitted to the mean axes."""
        needed = {"true_density": self.true_density, "poisson_ratio": self.poisson_ratio,
                  "youngs_modulus": self.youngs_modulus,
                  "equivalent_diameter": self.equivalent_diameter}
        missing = [k for k, v in needed.items() if v is None]
        if missing:
            raise ConfigError(f"material {self.name!r}: cannot write a record without "
                              f"{', '.join(missing)} (add the bench tests that give them)")
        mean = {k: None if v is None else v.mean for k, v in self.quantities().items()}
        d = self.equivalent_diameter
        particle = ParticleShape(
            diameter=d.mean,
            diameter_std=d.std if diameter_std else None,
            diameters=self.equivalent_diameters if diameter_std else None,
            template=None if spheres is None else Template(spheres=spheres),
            length=mean.get("length"), width=mean.get("width"),
            thickness=mean.get("thickness"), sphericity=mean.get("sphericity"),
            hundred_grain_mass=mean.get("hundred_grain_mass"),
            moisture_wet_basis=mean.get("moisture_wet_basis"),
        )
        return Material(name=self.name, display_name=self.display_name, kind="particle",
                        density=self.true_density.mean, poisson_ratio=self.poisson_ratio.mean,
                        youngs_modulus=self.youngs_modulus.mean,
                        shear_modulus=self.shear_modulus.mean, particle=particle,
                        source=self.source)


def derive_properties(m: BenchMeasurements) -> MaterialProperties:
    """Reduce every bench test given in ``m`` to repeat statistics of the derived properties."""
    out: dict[str, Summary] = {}
    if m.axes is not None:
        ell, w, t = (np.array(v) * units.MM for v in (m.axes.length_mm, m.axes.width_mm,
                                                     m.axes.thickness_mm))
        each = eq.equivalent_diameter(ell, w, t)
        out.update(length=Summary.of(ell), width=Summary.of(w), thickness=Summary.of(t),
                   equivalent_diameter=Summary.of(each),
                   sphericity=Summary.of(eq.sphericity(ell, w, t)))
        if np.size(each) > 1:
            out["equivalent_diameters"] = tuple(float(x) for x in np.ravel(each))
    if m.hundred_grain is not None:
        hg = m.hundred_grain
        out["hundred_grain_mass"] = Summary.of(
            eq.hundred_grain_mass(np.array(hg.mass_g) * units.G, hg.grain_count))
    if m.density is not None:
        dt = m.density
        rho = (np.array(dt.density_kg_m3) if dt.density_kg_m3 is not None else
               eq.true_density(np.array(dt.sample_mass_g) * units.G,
                               np.array(dt.water_volume_ml) * units.ML,
                               np.array(dt.combined_volume_ml) * units.ML))
        out["true_density"] = Summary.of(rho)
    if m.bulk_density is not None:
        out["bulk_density"] = Summary.of(eq.bulk_density(
            np.array(m.bulk_density.mass_g) * units.G,
            np.array(m.bulk_density.container_volume_ml) * units.ML))
        if "true_density" in out:
            out["porosity"] = Summary.of(eq.porosity(out["bulk_density"].mean,
                                                     out["true_density"].mean))
    if "true_density" in out:
        rho = out["true_density"].mean
        if "hundred_grain_mass" in out:
            grain = out["hundred_grain_mass"].mean / 100.0
            out["mass_equivalent_diameter"] = Summary.of(eq.mass_equivalent_diameter(grain, rho))
        if "equivalent_diameter" in out:
            out["sphere_mass"] = Summary.of(
                rho * eq.sphere_volume(out["equivalent_diameter"].mean))
    if m.moisture is not None:
        mt = m.moisture
        mwb = (np.array(mt.moisture_wet_basis_percent) * units.PERCENT
               if mt.moisture_wet_basis_percent is not None else
               eq.moisture_wet_basis(np.array(mt.wet_mass_g), np.array(mt.dry_mass_g)))
        out["moisture_wet_basis"] = Summary.of(mwb)
        out["moisture_dry_basis"] = Summary.of(eq.moisture_dry_basis(mwb))
    if m.poisson is not None:
        pt = m.poisson
        nu = (np.array(pt.poisson_ratio) if pt.poisson_ratio is not None else
              eq.poisson_ratio_from_compression(
                  *(np.array(getattr(pt, f)) * units.MM for f in
                    ("length_before_mm", "length_after_mm", "thickness_before_mm",
                     "thickness_after_mm"))))
        out["poisson_ratio"] = Summary.of(nu)
    if m.modulus is not None:
        e = _youngs_modulus(m.modulus, m.axes, out.get("poisson_ratio"))
        out["youngs_modulus"] = Summary.of(e)
        nu_mean = _modulus_poisson(m.modulus, out.get("poisson_ratio"))
        out["shear_modulus"] = Summary.of(eq.shear_modulus(e, nu_mean))
    if m.drop is not None:
        h0 = m.drop.release_height_mm * units.MM
        h1 = np.array(m.drop.rebound_height_mm) * units.MM
        out["rebound_height"] = Summary.of(h1)
        out["restitution"] = Summary.of(eq.restitution_from_drop(h0, h1))
    for test, angle_key, coeff_key in ((m.slide, "slide_angle", "static_friction"),
                                       (m.roll, "roll_angle", "rolling_friction")):
        if test is not None:
            a = np.array(test.angle_deg) * units.DEG
            out[angle_key] = Summary.of(a)
            out[coeff_key] = Summary.of(eq.friction_from_angle(a))
    if m.repose is not None:
        out["repose_angle"] = Summary.of(np.array(m.repose.angle_deg) * units.DEG)
    if m.discharge is not None:
        d = m.discharge
        rate = (np.array(d.rate_g_s) * units.G if d.rate_g_s is not None else
                np.array(d.mass_g) * units.G / np.array(d.time_s))
        out["discharge_rate"] = Summary.of(rate)
    if m.collision is not None:
        c = m.collision
        if c.restitution is not None:
            e = np.array(c.restitution)
        else:
            length, release = c.length_mm * units.MM, np.radians(c.release_angle_deg)
            e = ((_swing_speed(length, np.radians(c.target_swing_deg))
                  - _swing_speed(length, np.radians(c.striker_swing_deg)))
                 / _swing_speed(length, release))
        out["particle_restitution"] = Summary.of(e)
    return MaterialProperties(name=m.name, display_name=m.display_name,
                              wall_material=m.wall_material, source=m.source, **out)


def _modulus_poisson(test: ModulusTest, poisson: Summary | None) -> float:
    if test.poisson_ratio is not None:
        return test.poisson_ratio
    if poisson is None:
        raise ConfigError("modulus: needs a Poisson's ratio: add a [poisson] test or "
                          "modulus.poisson_ratio")
    return poisson.mean


def _youngs_modulus(test: ModulusTest, axes: AxesTest | None,
                    poisson: Summary | None) -> np.ndarray:
    if test.youngs_modulus_mpa is not None:
        return np.array(test.youngs_modulus_mpa) * units.MPA
    nu = _modulus_poisson(test, poisson)
    if test.length_mm is not None:
        ell, w, t = (np.array(v) * units.MM for v in (test.length_mm, test.width_mm,
                                                     test.thickness_mm))
    elif axes is not None:
        ell, w, t = (np.mean(v) * units.MM for v in (axes.length_mm, axes.width_mm,
                                                    axes.thickness_mm))
    else:
        raise ConfigError("modulus: needs the specimens' axes: give modulus.length_mm, "
                          "width_mm, thickness_mm or an [axes] test")
    r1, r1p = asae.radii_of_curvature(ell, w, t)
    return asae.apparent_modulus(np.array(test.force_n), np.array(test.deformation_mm)
                                 * units.MM, nu, r1, r1p)
