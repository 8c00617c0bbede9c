"""Plates, cylinders, triangle meshes and moving walls against the plane and mechanics."""

import math

import numpy as np
import pytest

from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Cylinder, Mesh, Plane, Plate
from tests.engine_cases import ACRYLIC, RADIUS, SOY, floor, hertz_e_star, model

DT = 2e-6
G = 9.81


def _rebound(wall, position, velocity, e=0.5, steps=None):
    state = ParticleState.spheres([position], RADIUS, SOY.density, velocity=[velocity])
    sim = Simulation(model(e), state, [wall], gravity=(0, 0, 0), dt=DT)
    sim.run(steps or int(4 * RADIUS / np.linalg.norm(velocity) / DT))
    assert sim.wall_contacts().i.size == 0, "still touching"
    return sim.state.velocity[0]


@pytest.mark.parametrize("wall", [
    Plate((0, 0, 0), (0, 0, 1), (1, 0, 0), (0.05, 0.05), "acrylic"),
    Mesh.rectangle((0, 0, 0), (0.05, 0.05), "acrylic"),
], ids=["plate", "mesh"])
def test_face_impacts_rebound_like_the_plane(wall):
    v_plane = _rebound(floor(), [0, 0, RADIUS + 1e-6], [0, 0, -1.0])
    v = _rebound(wall, [0.004, 0.003, RADIUS + 1e-6], [0, 0, -1.0])
    assert v[2] == pytest.approx(v_plane[2], rel=1e-9)
    assert v[2] == pytest.approx(0.5, rel=0.01)


def test_plate_edge_is_a_contact_and_the_far_side_too():
    plate = Plate((0, 0, 0), (0, 0, 1), (1, 0, 0), (0.05, 0.05), "acrylic")
    # head-on at the edge x = 0.025, in the plate's plane: the rim acts like a point wall
    v = _rebound(plate, [0.025 + RADIUS + 1e-6, 0, 0], [-1.0, 0, 0])
    assert v[0] > 0.45 and abs(v[2]) < 1e-12
    # from below, the plate is as solid as from above
    v = _rebound(plate, [0, 0, -RADIUS - 1e-6], [0, 0, 1.0])
    assert v[2] == pytest.approx(-0.5, rel=0.01)


def test_sphere_rolls_across_mesh_edges_without_a_bump():
    """Across the shared diagonal of a 2-triangle rectangle the sphere feels one contact:
    the duplicate edge contact of the neighbouring triangle is dropped."""
    mesh = Mesh.rectangle((0, 0, 0), (0.1, 0.1), "acrylic")
    sim_mesh, sim_plane = (_resting(w) for w in (mesh, floor()))
    for sim in (sim_mesh, sim_plane):
        sim.run(int(0.1 / sim.dt))  # 0.1 s at 0.3 m/s: crosses the diagonal y = x
    assert sim_mesh.state.position[0, 0] > 0.005
    assert np.allclose(sim_mesh.state.position, sim_plane.state.position, atol=1e-9)
    assert np.allclose(sim_mesh.state.velocity, sim_plane.state.velocity, atol=1e-6)


def test_a_tilted_triangle_pushes_along_the_analytic_normal_over_face_edge_and_vertex():
    """Spheres pressed 1 % of R into one tilted triangle, at rest without gravity: over its
    face (either side), just inside and just outside an edge (1 um), beyond an edge and
    beyond a vertex, each feels one contact, the Hertz force 4/3 E* sqrt(R) delta^1.5 along
    the line from the analytic closest point to its centre."""
    a, b, c = np.array([0.0, 0.0, 0.0]), np.array([0.05, 0.0, 0.01]), np.array([0.0, 0.04, 0.02])
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    out = -np.cross(n, b - a) / np.linalg.norm(b - a)  # in the plane, away from edge ab
    mid, centroid = 0.5 * (a + b), (a + b + c) / 3
    delta = 0.01 * RADIUS
    reach = RADIUS - delta
    # (closest point, the centre's direction from it)
    cases = [(centroid, n), (centroid, -n), (mid - 1e-6 * out, n),
             (mid, 1e-6 * out + reach * n), (mid, out + n), (a, 2 * a - b - c)]
    for k, (closest, away) in enumerate(cases):  # one at a time: they would touch each other
        away = away / np.linalg.norm(away)
        mesh = Mesh(np.array([a, b, c]), np.array([[0, 1, 2]]), "acrylic")
        state = ParticleState.spheres([closest + reach * away], RADIUS, SOY.density)
        sim = Simulation(model(e=1.0), state, [mesh], gravity=(0, 0, 0))
        sim.run(1)
        contacts = sim.wall_contacts()
        assert contacts.i.size == 1, k
        hertz = 4.0 / 3.0 * hertz_e_star(SOY, ACRYLIC) * np.sqrt(RADIUS) * delta ** 1.5
        assert np.allclose(contacts.force[0], hertz * away, rtol=1e-7, atol=1e-7 * hertz), k


def _resting(wall):
    mass = SOY.density * 4 / 3 * np.pi * RADIUS**3
    delta0 = (3 * mass * G / (4 * hertz_e_star(SOY, ACRYLIC) * np.sqrt(RADIUS))) ** (2 / 3)
    v = 0.3
    state = ParticleState.spheres([[-0.02, -0.005, RADIUS - delta0]], RADIUS, SOY.density,
                                  velocity=[[v, 0, 0]], angular_velocity=[[0, v / RADIUS, 0]])
    return Simulation(model(e=0.5, mu_s=0.5), state, [wall], gravity=(0, 0, -G))


@pytest.mark.parametrize("inside", [True, False])
def test_cylinder_shell_rebounds_inside_and_outside(inside):
    radius = 0.02
    cyl = Cylinder((0, 0, -0.05), (0, 0, 1), radius, 0.1, "acrylic")
    x0 = radius - RADIUS - 1e-6 if inside else radius + RADIUS + 1e-6
    v = _rebound(cyl, [x0, 0, 0], [1.0 if inside else -1.0, 0, 0])
    assert v[0] == pytest.approx(-0.5 if inside else 0.5, rel=0.01)
    assert abs(v[1]) + abs(v[2]) < 1e-9


def test_faceted_mesh_cylinder_holds_like_the_analytic_one():
    """A 96-facet STL-style cylinder and the exact one rebound a radial hit at a facet's
    middle alike (the flat face sits 0.05 % inside the circle). (A hit on the concave edge
    between two facets touches both faces: two contacts, each damped with the full m*,
    rebound lower; meshes fine enough for the particle size make that rare.)"""
    radius = 0.02
    exact = Cylinder((0, 0, -0.05), (0, 0, 1), radius, 0.1, "acrylic")
    mesh = Mesh.cylinder((0, 0, -0.05), radius, 0.1, "acrylic", segments=96)
    mid = math.pi / 96  # the middle of the first facet
    u = np.array([math.cos(mid), math.sin(mid), 0.0])
    v_exact = _rebound(exact, (radius - RADIUS - 0.5e-3) * u, u)
    v_mesh = _rebound(mesh, (radius - RADIUS - 0.5e-3) * u, u)
    assert v_mesh @ u == pytest.approx(v_exact @ u, rel=0.01)
    assert v_exact @ u == pytest.approx(-0.5, rel=0.01)


def test_stl_round_trip(tmp_path):
    mesh = Mesh.cylinder((0, 0, 0), 0.02, 0.12, "acrylic", segments=12)
    path = tmp_path / "cyl.stl"
    mesh.to_stl(path)
    back = Mesh.from_stl(path, "acrylic")
    assert back.faces.shape == mesh.faces.shape
    a = np.sort(mesh.vertices[mesh.faces].reshape(-1, 9), axis=0)
    b = np.sort(back.vertices[back.faces].reshape(-1, 9), axis=0)
    assert np.allclose(a, b, atol=1e-9)  # STL stores float32


def test_resting_sphere_loads_the_floor_with_its_weight():
    sim = _resting(floor())
    sim.state.velocity[:] = 0
    sim.state.angular_velocity[:] = 0
    sim.run(2000)
    weight = sim.state.mass[0] * G
    assert sim.wall_force(0)[2] == pytest.approx(-weight, rel=1e-3)
    assert sim.wall_contacts().force[0, 2] == pytest.approx(weight, rel=1e-3)


def test_moving_wall_with_time_dependent_velocity_lifts_a_sphere():
    """A floor accelerating upward at a = 2 m/s^2 (velocity a t, a function of time) carries
    a resting sphere: both follow z = z0 + a t^2 / 2 (exact under the midpoint rule)."""
    a = 2.0
    lift = Plane((0, 0, 0), (0, 0, 1), "acrylic", velocity=lambda t: (0.0, 0.0, a * t))
    sim = _resting(lift)
    sim.state.velocity[:] = 0
    sim.state.angular_velocity[:] = 0
    z0 = sim.state.position[0, 2]
    t_end = 0.2
    sim.run(round(t_end / sim.dt))
    t = sim.time
    assert sim._walls.geom[0, 2] == pytest.approx(a * t**2 / 2, rel=1e-9)
    assert sim.state.velocity[0, 2] == pytest.approx(a * t, rel=0.01)
    # the overlap grows with the load m (g + a): the sphere sits slightly lower
    assert sim.state.position[0, 2] - z0 == pytest.approx(a * t**2 / 2, abs=2e-5)


def test_sphere_leaving_the_bounds_is_removed_and_stops_counting():
    """A bean rolling off a finite plate falls out of the simulation's bounds: it is removed
    (no longer moved or touched); the one left on the plate goes on."""
    plate = Plate((0, 0, 0), (0, 0, 1), (1, 0, 0), (0.05, 0.05), "acrylic")
    state = ParticleState.spheres([[0.02, 0, RADIUS], [-0.01, 0, RADIUS]], RADIUS, SOY.density,
                                  velocity=[[0.5, 0, 0], [0, 0, 0]])
    sim = Simulation(model(e=0.5, mu_s=0.5), state, [plate],
                     bounds=((-0.1, -0.1, -0.05), (0.1, 0.1, 0.1)))
    sim.run(int(0.3 / sim.dt))
    assert list(state.removed) == [True, False]
    assert np.all(state.velocity[0] == 0)
    where = state.position[0].copy()
    sim.run(1000)
    assert np.array_equal(state.position[0], where)
    assert state.kinetic_energy() < 1e-9  # only the resting bean counts


def _pressed_on(wall, centre, push):
    """A sphere at rest at its static Hertz overlap against ``wall``, pressed on it by a
    body force g along ``push`` (gravity turned towards the wall)."""
    mass = SOY.density * 4 / 3 * np.pi * RADIUS**3
    delta0 = (3 * mass * G / (4 * hertz_e_star(SOY, ACRYLIC) * np.sqrt(RADIUS))) ** (2 / 3)
    push = np.asarray(push, float)
    state = ParticleState.spheres([np.asarray(centre) + delta0 * push], RADIUS, SOY.density)
    return Simulation(model(e=0.5, mu_s=MU_S), state, [wall], gravity=tuple(G * push))


MU_S = 0.4
V_WALL = 0.1


@pytest.mark.parametrize("case", ["plate", "cylinder"])
def test_a_wall_sliding_under_a_resting_sphere_sets_it_rolling_at_two_sevenths(case):
    """A wall that moves along itself at V under a sphere at rest drags it by sliding
    friction mu m g until its contact point moves with the wall: v = mu g t and R w = 5/2
    mu g t, so slip ends at t* = 2 V / (7 mu g) with v = 2 V / 7 and R w = 5 V / 7, and it
    rolls on (no rolling friction). The plate: a horizontal plate moving along x under
    gravity; the cylinder: the lift's case, its inner surface moving up along its axis
    past a sphere pressed against it (gravity turned outwards, along x). At 0.5 and 0.9 t*
    the speed is mu g t within 1 % (the Coulomb limit, reached within a few steps of the
    start); at 2 t* and 3 t* it is 2 V / 7 and the spin 5 V / (7 R) within 0.5 % (the
    tangential spring's last oscillations, the overlap's lever arm: 6e-4 measured). A
    wall velocity left out of the contact leaves the sphere at rest."""
    if case == "plate":
        wall = Plate((0, 0, 0), (0, 0, 1), (1, 0, 0), (0.1, 0.1), "acrylic",
                     velocity=(V_WALL, 0.0, 0.0))
        sim = _pressed_on(wall, (0, 0, RADIUS), (0, 0, -1))
        along = 0  # moves along x
    else:
        radius = 0.05
        wall = Cylinder((0, 0, -0.05), (0, 0, 1), radius, 0.1, "acrylic",
                        velocity=(0.0, 0.0, V_WALL))
        sim = _pressed_on(wall, (radius - RADIUS, 0, 0), (1, 0, 0))
        along = 2  # moves along z
    t_star = 2 * V_WALL / (7 * MU_S * G)
    speeds = {}
    for t in (0.5, 0.9, 2.0, 3.0):
        sim.run(round(t * t_star / sim.dt) - sim.step)
        s = sim.state
        # friction along the wall's motion at the contact spins the sphere about -y
        speeds[t] = (s.velocity[0, along], -s.angular_velocity[0, 1] * RADIUS)
    for t in (0.5, 0.9):  # still sliding: the slip lasts t*
        assert speeds[t][0] == pytest.approx(MU_S * G * t * t_star, rel=0.01), (t, speeds)
    for t in (2.0, 3.0):
        assert speeds[t][0] == pytest.approx(2 / 7 * V_WALL, rel=0.005), (t, speeds)
        assert speeds[t][1] == pytest.approx(5 / 7 * V_WALL, rel=0.005), (t, speeds)
