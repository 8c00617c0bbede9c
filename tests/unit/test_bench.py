"""Bench measurement files: parsing (TOML, CSV), reduction and bad data."""

import numpy as np
import pytest

from demcal.errors import ConfigError
from demcal.materials import (
    derive_properties,
    load_material,
    load_measurements,
    parse_measurements,
    save_material,
)


def test_example_toml_and_csv_give_identical_measurements(examples_dir):
    toml = load_measurements(examples_dir / "my_soybean.toml")
    csv = load_measurements(examples_dir / "my_soybean.csv")
    assert toml == csv


def test_example_reduces_every_test_with_repeat_statistics(examples_dir):
    m = load_measurements(examples_dir / "my_soybean.toml")
    p = derive_properties(m)
    ell, w, t = (np.array(v) * 1e-3 for v in (m.axes.length_mm, m.axes.width_mm,
                                              m.axes.thickness_mm))
    # the paper's Eq 1, written out: the geometric mean of the three axes
    assert p.equivalent_diameter.mean == pytest.approx(np.cbrt(ell * w * t).mean(), rel=1e-12)
    assert p.equivalent_diameter.n == 12
    assert p.true_density.n == 3 and 1200 < p.true_density.mean < 1300
    assert p.youngs_modulus.n == 10
    assert 40e6 < p.youngs_modulus.minimum < p.youngs_modulus.maximum < 120e6
    # G per bean with the mean Poisson's ratio, as the paper does
    assert p.shear_modulus.mean == pytest.approx(
        p.youngs_modulus.mean / (2 * (1 + p.poisson_ratio.mean)))
    assert p.restitution.mean == pytest.approx(
        np.sqrt(np.array(m.drop.rebound_height_mm) / 250.0).mean())
    assert p.porosity.mean == pytest.approx(1 - p.bulk_density.mean / p.true_density.mean)


def test_derived_material_record_round_trips(examples_dir, tmp_path):
    p = derive_properties(load_measurements(examples_dir / "my_soybean.toml"))
    material = p.to_material()
    back = load_material(save_material(material, tmp_path / "my_soybean.toml"))
    assert back.density == pytest.approx(p.true_density.mean)
    assert back.particle.diameter == pytest.approx(p.equivalent_diameter.mean)
    assert back.particle.diameter_std == pytest.approx(p.equivalent_diameter.std)


def test_a_record_needs_density_modulus_and_size():
    p = derive_properties(parse_measurements({"axes": {"length_mm": 7, "width_mm": 6,
                                                       "thickness_mm": 5}}, "t"))
    with pytest.raises(ConfigError, match="true_density, poisson_ratio, youngs_modulus"):
        p.to_material()


def test_modulus_needs_poisson_and_axes():
    with pytest.raises(ConfigError, match="needs a Poisson's ratio"):
        derive_properties(parse_measurements(
            {"modulus": {"force_n": [10], "deformation_mm": [0.3]}}, "t"))
    with pytest.raises(ConfigError, match="needs the specimens' axes"):
        derive_properties(parse_measurements(
            {"modulus": {"force_n": [10], "deformation_mm": [0.3], "poisson_ratio": 0.3}}, "t"))


def test_discharge_and_collision_repeats_reduce_to_targets_with_standard_errors():
    """A stopwatch-and-scale discharge (mass and time per repeat) gives rates m / t; a
    pendulum collision (swing angles) gives e = (v_target - v_striker) / v_release with
    v = sqrt(2 g L (1 - cos angle)), written out here; each reduces to a target whose
    standard error is the repeats' std / sqrt(n) on n - 1 degrees of freedom."""
    from demcal.rsm.refine import Target

    m = parse_measurements({
        "discharge": {"mass_g": [500, 500, 480, 500], "time_s": [2.40, 2.52, 2.31, 2.46],
                      "silo_diameter_mm": 100, "orifice_diameter_mm": 40,
                      "fill_height_mm": 120},
        "collision": {"length_mm": 500, "release_angle_deg": 30,
                      "target_swing_deg": [20.1, 19.5, 20.6],
                      "striker_swing_deg": [9.8, 10.5, -1.0]}}, "lab.toml")
    p = derive_properties(m)
    rates = np.array([0.5 / 2.40, 0.5 / 2.52, 0.48 / 2.31, 0.5 / 2.46])
    assert p.discharge_rate.mean == pytest.approx(rates.mean(), rel=1e-12)
    assert p.discharge_rate.std == pytest.approx(rates.std(ddof=1), rel=1e-12)
    assert p.discharge_rate.n == 4

    def speed(deg):
        return np.sign(deg) * np.sqrt(2 * 9.80665 * 0.5 * (1 - np.cos(np.radians(deg))))

    e = (speed(np.array([20.1, 19.5, 20.6])) - speed(np.array([9.8, 10.5, -1.0]))) / speed(30)
    assert p.particle_restitution.mean == pytest.approx(e.mean(), rel=1e-12)
    assert p.particle_restitution.n == 3
    assert m.collision.impact_speed_m_s() == pytest.approx(speed(30), rel=1e-12)
    for summary, values in ((p.discharge_rate, rates), (p.particle_restitution, e)):
        target = Target.from_summary(summary.mean, summary.std, summary.n)
        assert target.standard_error == pytest.approx(values.std(ddof=1) / np.sqrt(values.size),
                                                      rel=1e-12)
        assert target.df == values.size - 1


@pytest.mark.parametrize(("raw", "needles"), [
    ({"density": {"density_kg_m3": [-3]}}, ["density.density_kg_m3.0 = -3", "greater than 0"]),
    ({"poisson": {"poisson_ratio": [0.2, 0.7]}}, ["poisson.poisson_ratio.1 = 0.7", "0.5"]),
    ({"axes": {"length_mm": [7, 7], "width_mm": [6], "thickness_mm": [5, 5]}},
     ["pair up", "width_mm: 1 values"]),
    ({"axes": {"length_mm": [5], "width_mm": [6], "thickness_mm": [5]}}, ["longest axis"]),
    ({"density": {"density_kg_m3": [1250], "sample_mass_g": [25]}}, ["not both"]),
    ({"moisture": {"wet_mass_g": [5]}}, ["missing: dry_mass_g"]),
    ({"drop": {"rebound_height_mm": [300]}}, ["exceed the release height"]),
    ({"slide": {"angle_deg": [95]}}, ["slide.angle_deg.0 = 95", "less than 90"]),
    ({"slide": {"angle_deg": []}}, ["slide.angle_deg"]),
    ({"roll": {"angle_deg": ["steep"]}}, ["roll.angle_deg.0 = 'steep'"]),
    ({"rolling": {"angle_deg": [2]}}, ["rolling: unknown field"]),
    ({"drop": {}}, ["drop.rebound_height_mm: required field is missing"]),
    ({"discharge": {"rate_g_s": [200], "silo_diameter_mm": 100, "orifice_diameter_mm": 120,
                    "fill_height_mm": 100}}, ["orifice_diameter_mm 120.0 must be below"]),
    ({"discharge": {"mass_g": [500], "silo_diameter_mm": 100, "orifice_diameter_mm": 40,
                    "fill_height_mm": 100}}, ["missing: time_s"]),
    ({"discharge": {"rate_g_s": [200], "silo_diameter_mm": 100, "orifice_diameter_mm": 40,
                    "fill_height_mm": 100, "container": "hopper"}}, ["hopper_half_angle_deg"]),
    ({"collision": {"restitution": [1.4]}}, ["collision.restitution.0 = 1.4"]),
    ({"collision": {"length_mm": 500, "release_angle_deg": 30, "target_swing_deg": [20, 19],
                    "striker_swing_deg": [10]}}, ["pair up"]),
    ({"collision": {"length_mm": 500}}, ["missing: release_angle_deg"]),
])
def test_bad_measurements_name_section_field_and_value(raw, needles):
    with pytest.raises(ConfigError) as info:
        parse_measurements(raw, "lab.toml")
    message = str(info.value)
    assert message.startswith("lab.toml: ")
    for needle in needles:
        assert needle in message


def test_bad_csv_files(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("section,field,value\nslide,angle_deg,26.1\nslide,angle_deg,abc\n")
    with pytest.raises(ConfigError, match=r"line 3: slide.angle_deg = 'abc': not a finite number"):
        load_measurements(path)
    path.write_text("test,field,value\n")
    with pytest.raises(ConfigError, match="header"):
        load_measurements(path)
    path.write_text("section,field,value\nslide,angle_deg\n")
    with pytest.raises(ConfigError, match="expected 3 cells"):
        load_measurements(path)
    with pytest.raises(ConfigError, match="unknown measurement file type"):
        load_measurements(tmp_path / "m.xlsx")
    with pytest.raises(ConfigError, match="file not found"):
        load_measurements(tmp_path / "none.csv")
