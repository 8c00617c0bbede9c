"""How derived quantities are shown at the edges: label, unit, field-name suffix, source."""

from __future__ import annotations

from dataclasses import dataclass

from demcal import units
from demcal.materials.records import Interaction, Material


@dataclass(frozen=True)
class Display:
    label: str
    unit: str  # as printed
    suffix: str  # appended to the key in machine-readable output ("" if dimensionless)
    factor: float  # SI value * factor = displayed value
    method: str


_ONE = 1.0
QUANTITIES: dict[str, Display] = {
    "length": Display("Length L", "mm", "mm", 1 / units.MM, "caliper"),
    "width": Display("Width W", "mm", "mm", 1 / units.MM, "caliper"),
    "thickness": Display("Thickness T", "mm", "mm", 1 / units.MM, "caliper"),
    "equivalent_diameter": Display("Equivalent diameter", "mm", "mm", 1 / units.MM,
                                   "Eq 1 (LWT)^1/3"),
    "sphericity": Display("Sphericity", "%", "percent", 1 / units.PERCENT, "Eq 2 D_es/L"),
    "hundred_grain_mass": Display("Hundred-grain mass", "g", "g", 1 / units.G, "balance"),
    "true_density": Display("True density", "kg/m³", "kg_m3", _ONE, "water displacement"),
    "bulk_density": Display("Bulk density", "kg/m³", "kg_m3", _ONE, "filled container"),
    "porosity": Display("Porosity", "%", "percent", 1 / units.PERCENT, "1 - bulk/true"),
    "mass_equivalent_diameter": Display("Mass-equivalent diameter", "mm", "mm", 1 / units.MM,
                                        "(6 m / π ρ)^1/3"),
    "sphere_mass": Display("DEM sphere mass", "mg", "mg", 1e6, "ρ π D_es³ / 6"),
    "moisture_wet_basis": Display("Moisture (wet basis)", "%", "percent", 1 / units.PERCENT,
                                  "(M1 - M2) / M1"),
    "moisture_dry_basis": Display("Moisture (dry basis)", "%", "percent", 1 / units.PERCENT,
                                  "M_wb / (1 - M_wb)"),
    "poisson_ratio": Display("Poisson's ratio", "-", "", _ONE, "Eq 3"),
    "youngs_modulus": Display("Young's modulus", "MPa", "mpa", 1 / units.MPA,
                              "Eq 4-5, ASAE S368.4"),
    "shear_modulus": Display("Shear modulus", "MPa", "mpa", 1 / units.MPA, "Eq 6"),
    "rebound_height": Display("Drop rebound height", "mm", "mm", 1 / units.MM, "bench"),
    "restitution": Display("Restitution (wall, bench)", "-", "", _ONE, "Eq 7 √(h/H)"),
    "slide_angle": Display("Slide angle", "°", "deg", 1 / units.DEG, "bench"),
    "static_friction": Display("Static friction (wall, bench)", "-", "", _ONE, "Eq 9 tan α_s"),
    "roll_angle": Display("Roll angle", "°", "deg", 1 / units.DEG, "bench"),
    "rolling_friction": Display("Rolling friction (wall, bench)", "-", "", _ONE, "tan α_r"),
    "repose_angle": Display("Repose angle (cylinder lift)", "°", "deg", 1 / units.DEG, "bench"),
    "discharge_rate": Display("Discharge rate (orifice)", "g/s", "g_s", 1 / units.G,
                              "bench: rate, or mass / time"),
    "particle_restitution": Display("Restitution (grain on grain, bench)", "-", "", _ONE,
                                    "pendulums: (v₂' − v₁') / v₁"),
}


def field_name(key: str) -> str:
    """Machine-readable name of a quantity, with its unit: ``equivalent_diameter_mm``."""
    suffix = QUANTITIES[key].suffix
    return f"{key}_{suffix}" if suffix else key


def record_value(key: str, material: Material | None,
                 interaction: Interaction | None) -> float | None:
    """The SI value a stored record holds for a derived quantity, if any."""
    particle = material.particle if material is not None else None
    from_material = {
        "length": particle and particle.length, "width": particle and particle.width,
        "thickness": particle and particle.thickness,
        "equivalent_diameter": particle and particle.diameter,
        "sphericity": particle and particle.sphericity,
        "hundred_grain_mass": particle and particle.hundred_grain_mass,
        "moisture_wet_basis": particle and particle.moisture_wet_basis,
        "true_density": material and material.density,
        "poisson_ratio": material and material.poisson_ratio,
        "youngs_modulus": material and material.youngs_modulus,
        "shear_modulus": material and material.shear_modulus,
    }
    if key in from_material:
        return from_material[key] or None
    if interaction is not None and key in ("restitution", "static_friction",
                                           "rolling_friction"):
        return getattr(interaction, key)
    return None
