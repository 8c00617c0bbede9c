"""The orifice discharge test's parts against answers known without it: the rate and time
read from a curve of known slope, the batch-means interval's coverage on noisy curves, the
mass a silo holds above its orifice, and the orifice's geometry."""

import math

import numpy as np
import pytest

from demcal.engine.state import ParticleState
from demcal.engine.triggers import MassAbove
from demcal.experiments import DischargeTest
from demcal.experiments.grains import Bodies
from demcal.geometry.walls import Mesh
from demcal.materials.shapes import fitted

W, T0, MASS = 0.25, 0.12, 0.6  # kg/s, s (the flow's start), kg


def _curve(dt=0.005, noise=0.0, seed=0):
    """A discharge of ``MASS`` at rate ``W`` from ``T0``, sampled every ``dt``, with white
    noise of ``noise`` kg on each sample (the scale's jitter)."""
    t = np.arange(0.0, T0 + 0.8 * MASS / W, dt)
    m = np.clip(W * (t - T0), 0.0, MASS)
    return t, m + np.random.default_rng(seed).normal(0.0, noise, t.size)


def test_a_straight_curve_gives_its_slope_and_its_times():
    t, m = _curve()
    v = DischargeTest()._measure(t, m, MASS, 0.5 * MASS)
    assert v["discharge_rate_kg_s"] == pytest.approx(W, rel=1e-9)
    lo, hi = v["discharge_rate_ci95_kg_s"]
    assert lo <= W <= hi and hi - lo < 1e-9 * W
    assert v["flow_start_s"] == pytest.approx(T0, abs=1e-9)
    assert v["discharge_time_s"] == pytest.approx(T0 + 0.5 * MASS / W, abs=1e-9)
    assert v["discharge_rate_r2"] == pytest.approx(1.0, abs=1e-12)


def test_the_batch_interval_holds_the_rate_19_times_in_20():
    """On 200 curves with independent noise, the 95 % interval from 5 batches holds the
    true rate in 183 or more (the binomial 0.1 % quantile at 95 % is 180; at 90 %, 176 or
    more happen only 1 % of the time, so a too-narrow interval fails here)."""
    test = DischargeTest()
    held = 0
    for seed in range(200):
        t, m = _curve(noise=0.004, seed=seed)
        lo, hi = test._measure(t, m, MASS, 0.5 * MASS)["discharge_rate_ci95_kg_s"]
        held += lo <= W <= hi
    assert held >= 183, held


def test_the_fitted_part_needs_samples():
    t, m = _curve(dt=0.2)
    with pytest.raises(Exception, match="record_every_s"):
        DischargeTest()._measure(t, m, MASS, 0.5 * MASS)


class _Run:
    def __init__(self, state):
        self.state = state


def test_the_mass_above_the_orifice_counts_centres_above_it():
    z = np.array([-0.01, -1e-6, 0.0, 1e-6, 0.02, 0.05])
    pos = np.column_stack([np.zeros(6), np.zeros(6), z])
    state = ParticleState.spheres(pos, 0.002, 1000.0)
    mass = 1000.0 * 4.0 / 3.0 * math.pi * 0.002**3
    assert MassAbove(0.0).value(_Run(state), {}) == pytest.approx(3 * mass, rel=1e-12)
    state.body[4] = -2  # a sphere that left the run (ParticleState.removed)
    assert MassAbove(0.0).value(_Run(state), {}) == pytest.approx(2 * mass, rel=1e-12)
    assert MassAbove(-0.02).value(_Run(state), {}) == pytest.approx(5 * mass, rel=1e-12)


def test_a_clump_counts_by_its_centre_with_its_whole_mass():
    grain = fitted(7.49e-3, 7.33e-3, 6.58e-3, 2)
    centre = np.array([[0.0, 0.0, 0.001], [0.0, 0.0, -0.001], [0.01, 0.0, 0.03]])
    bodies = Bodies(grain, centre, np.tile([1.0, 0.0, 0.0, 0.0], (3, 1)), np.full(3, 7.1e-3))
    state = bodies.state(1252.0)
    each = 1252.0 * math.pi / 6.0 * 7.1e-3**3  # equal-volume diameter 7.1 mm
    assert MassAbove(0.0).value(_Run(state), {}) == pytest.approx(2 * each, rel=1e-9)


def test_the_orifice_ring_and_the_hopper_cone():
    r0, r1, n = 0.02, 0.06, 96
    ring = Mesh.annulus((0.0, 0.0, 0.0), r0, r1, "acrylic", segments=n)
    radii = np.hypot(ring.vertices[:, 0], ring.vertices[:, 1])
    assert np.allclose(np.sort(np.unique(radii.round(12))), [r0, r1])
    assert np.all(ring.vertices[:, 2] == 0.0)
    tri = ring.vertices[ring.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                axis=1).sum()
    polygon = 0.5 * n * math.sin(2 * math.pi / n)  # of a unit circle's inscribed n-gon
    assert area == pytest.approx(polygon * (r1**2 - r0**2), rel=1e-12)
    cone = Mesh.frustum((0.0, 0.0, 0.0), r0, r1, 0.07, "acrylic", segments=n)
    low = cone.vertices[:, 2] == 0.0
    assert np.allclose(np.hypot(*cone.vertices[low, :2].T), r0)
    assert np.allclose(np.hypot(*cone.vertices[~low, :2].T), r1)
    assert np.allclose(cone.vertices[~low, 2], 0.07)


def test_the_hopper_cone_and_the_bulk_volume():
    """The cone rises (R - r0) / tan(angle) and the volume to a level is the frustum's plus
    the cylinder's above it."""
    test = DischargeTest(container="hopper", hopper_half_angle_deg=30.0, fill_height_mm=150)
    h = 0.030 / math.tan(math.radians(30.0))
    assert test._cone_height() == pytest.approx(h, rel=1e-12)
    frustum = math.pi * h / 3 * (0.02**2 + 0.02 * 0.05 + 0.05**2)
    assert test._volume(0.15) == pytest.approx(frustum + math.pi * 0.05**2 * (0.15 - h),
                                               rel=1e-12)
    assert DischargeTest()._cone_height() == 0.0


def test_a_small_silos_rate_is_beverloos():
    """One discharge of SN29 beans (d 7.1 mm) from a 70 mm silo through a 35 mm orifice
    against Beverloo's law with Nedderman's constants, C = 0.58 and k = 1.5, at the run's
    own bulk density. The tolerance: C 0.55-0.65 over Beverloo et al.'s (1961) materials
    (-5 %, +12 % about 0.58); k 1.4-1.6 (-7 %, +7 % in (D0 - k d)^2.5 here); one fill's
    scatter, 8 % between fills (20 fills, benchmarks/twin.py), at 2.5 sd, +-20 %. So the
    rate lies within 0.71-1.44 of Beverloo's. The silo is 2 orifices wide, not Nedderman's
    2.5: in a 120 mm silo (benchmarks/beverloo.py, docs/benchmarks.md) the rate is
    0.92-1.00 of the same law at 32-48 mm and B2 0.3, so the narrow wall is inside the
    band. It catches a rate off by a third: a wrong gravity, mass, orifice or window of the
    fit."""
    from demcal.experiments import ContactParameters

    test = DischargeTest(silo_diameter_mm=70.0, orifice_diameter_mm=35.0,
                         fill_height_mm=80.0)
    v = test.run(ContactParameters(), seed=0).values
    d = test.particle.particle.diameter
    beverloo = (0.58 * v["bulk_density_kg_m3"] * math.sqrt(9.81)
                * (0.035 - 1.5 * d) ** 2.5)
    assert 0.71 <= v["discharge_rate_kg_s"] / beverloo <= 1.44, (v["discharge_rate_kg_s"],
                                                                 beverloo)
    # the fitted part is straight: the flow is steady there
    assert v["discharge_rate_r2"] > 0.98
