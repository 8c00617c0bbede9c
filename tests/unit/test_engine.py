"""Engine plumbing: neighbour search vs brute force, reproducibility, bad input."""

import numba
import numpy as np
import pytest

from demcal.contact.hertz_mindlin import HertzMindlin, damping_beta
from demcal.engine import layout
from demcal.engine.clumps import ClumpTemplate
from demcal.engine.layout import CellGrid, ChunkBuffers, Spheres, law_tables
from demcal.engine.pairs import build_neighbours, contact_scratch, particle_forces
from demcal.engine.simulation import (
    Simulation,
    UnstableSimulationError,
    UnstableTimestepError,
    pair_book,
)
from demcal.engine.state import ParticleState
from demcal.errors import ConfigError
from demcal.geometry.walls import Plane
from demcal.materials import Interaction
from tests.engine_cases import ACRYLIC, RADIUS, SOY, floor, model, random_cluster, wall_impact


def _forces(sim, brute):
    """Contact forces with the simulation's cell grid, or (brute) with a grid of one cell,
    where every pair is a candidate."""
    s, t = sim.state, sim.tables
    n = s.n
    force, torque = np.zeros((n, 3)), np.zeros((n, 3))
    flags = np.zeros(3, np.int64)
    spheres = Spheres(s.position, s.velocity, s.angular_velocity, s.radius, s.mass,
                      s.material_type, s.body)
    pair = law_tables(t.e_star, t.g_star, t.beta, t.static_friction, t.rolling_friction,
                      t.rolling_model, t.rolling_damping)
    grid = sim._grid
    if brute:  # one cell holding everything: every pair is a candidate
        grid = CellGrid(1e3, np.zeros(1, np.int64), np.zeros(n, np.int64), np.zeros(7))
    book = build_neighbours(s.position, s.radius, s.body, 0.3 * RADIUS, grid, pair_book(n),
                            pair_book(n, 1))
    buffers = ChunkBuffers(*(np.zeros_like(a) for a in sim._pairs.buffers))
    particle_forces(spheres, pair, book, contact_scratch(n, book.nbr.size), sim.dt, force,
                    torque, 0.5, flags, buffers, True)
    assert flags[0] == layout.OK
    start, partners, touch = book.start, book.nbr, book.touch
    rows = np.repeat(np.arange(n), np.diff(start))
    pairs = {(int(rows[q]), int(partners[q])) for q in np.nonzero(touch[:start[-1]])[0]}
    return force, torque, pairs


@pytest.mark.parametrize("rolling", ["standard", "cdt_relative", "epsd"])
def test_cell_list_finds_exactly_the_brute_force_contacts(rolling):
    sim = Simulation(model(mu_s=0.4, mu_r=0.05, rolling=rolling), random_cluster(), [],
                     gravity=(0, 0, 0))
    f_cell, t_cell, p_cell = _forces(sim, brute=False)
    f_brute, t_brute, p_brute = _forces(sim, brute=True)
    assert len(p_cell) > 20
    assert p_cell == p_brute
    scale = np.abs(f_brute).max()
    assert np.abs(f_cell - f_brute).max() < 1e-12 * scale
    assert np.abs(t_cell - t_brute).max() < 1e-12 * np.abs(t_brute).max()


def test_same_input_same_bits():
    runs = []
    for _ in range(2):
        sim = Simulation(model(mu_s=0.4, mu_r=0.05), random_cluster(seed=3), [floor()])
        sim.run(300)
        runs.append(sim.state.position.copy())
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                    reason="needs two threads: on one, it would compare serial with serial")
def test_serial_and_parallel_pair_loops_give_the_same_bits(monkeypatch):
    from demcal.engine import simulation

    monkeypatch.setattr(simulation, "PARALLEL_MIN_SPHERES", 1)
    runs = []
    for threads in (1, 2):  # 1: the serial loop; 2: the parallel one
        sim = Simulation(model(mu_s=0.4, mu_r=0.05), random_cluster(seed=5), [floor()],
                         threads=threads)
        sim.run(300)
        runs.append(sim.state.position.copy())
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
@pytest.mark.parametrize("floor_speed", [0.0, 0.01])
def test_a_team_of_threads_and_two_regions_per_step_give_the_serial_bits(monkeypatch,
                                                                         floor_speed):
    """On two threads, spheres only with walls still run as a team over the steps between
    list rebuilds (``demcal.engine.steps.team_steps``); a moving wall takes the two
    parallel regions per step. Both, cut into calls of 149 steps, give the serial run's
    bits, wall loads too."""
    from demcal.engine import simulation

    monkeypatch.setattr(simulation, "PARALLEL_MIN_SPHERES", 1)
    runs = []
    for threads in (1, 2):
        wall = Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "acrylic",
                     velocity=(0.0, 0.0, floor_speed))
        sim = Simulation(model(mu_s=0.4, mu_r=0.05, rolling="cdt_relative"),
                         random_cluster(seed=7), [wall], threads=threads)
        for _ in range(20):
            sim.run(149)
        runs.append((sim.state.position.copy(), sim.state.angular_velocity.copy(),
                     sim.wall_contacts().force, sim.wall_force(0).copy(),
                     sim.wall_impulse(0).copy()))
    assert runs[0][2].size > 0  # the floor was touched
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
def test_a_sphere_too_fast_on_two_threads_stops_the_run_as_on_one(monkeypatch):
    """64 spheres falling freely under a huge gravity: the team of threads stops at the step
    and names the sphere that the serial loop names."""
    from demcal.engine import simulation

    monkeypatch.setattr(simulation, "PARALLEL_MIN_SPHERES", 1)
    messages = []
    for threads in (1, 2):
        state = random_cluster(seed=2)
        dt = Simulation(model(), state, [], gravity=(0, 0, 0)).dt
        sim = Simulation(model(), state, [floor()], gravity=(0, 0, -5.0 / (40.5 * dt)),
                         max_speed=5.0, threads=threads)
        with pytest.raises(UnstableSimulationError) as err:
            sim.run(100)
        messages.append((str(err.value), sim.step))
    assert messages[0] == messages[1]
    assert "exceeded max_speed = 5.0 m/s" in messages[0][0]


@pytest.mark.parametrize("rolling", ["cdt_relative", "epsd"])
def test_a_run_cut_into_short_calls_gives_the_same_bits(rolling):
    """Contact histories stay in the contact lists between steps and reach the pair and wall
    books when the compiled loop returns: a run stopped every 7 steps by an observer (and
    its contact forces read there) is the same bits as one call, walls and springs alike."""
    runs = []
    for every in (None, 7):
        sim = Simulation(model(mu_s=0.4, mu_r=0.05, rolling=rolling), random_cluster(seed=3),
                         [floor()])
        if every:
            sim.add_observer(every, lambda s: (s.particle_contacts(), s.wall_contacts()))
        sim.run(3000)
        c, w = sim.particle_contacts(), sim.wall_contacts()
        assert sim.contacts() > 0 and w.i.size > 0  # pairs and wall contacts both touched
        runs.append((sim.state.position.copy(), sim.state.angular_velocity.copy(), c.force,
                     w.force))
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)


def test_observers_run_on_their_interval():
    sim = wall_impact(0.5)
    seen = []
    sim.add_observer(7, lambda s: seen.append(s.step))
    sim.run(30)
    assert seen == [7, 14, 21, 28] and sim.step == 30


def test_damping_beta_limits():
    """Its value is tested by what it does: the restitution of impacts damped by it
    (tests/physics/test_impacts.py, within 1 % of the target). Here its limits: none at
    e = 1, more damping for a lower e, and a clear error outside (0, 1]."""
    assert damping_beta(1.0) == 0.0
    betas = [damping_beta(e) for e in (0.9, 0.5, 0.1, 0.01)]
    assert all(b > 0 for b in betas) and betas == sorted(betas)
    with pytest.raises(ConfigError, match=r"restitution = 1.2: must be in \(0, 1\]"):
        damping_beta(1.2)


def test_bad_engine_input_meets_clear_errors():
    with pytest.raises(ConfigError, match="every radius must be > 0"):
        ParticleState.spheres([[0, 0, 0]], -0.001, SOY.density)
    with pytest.raises(ValueError, match="less than or equal to 1"):
        Interaction(materials=("a", "b"), restitution=1.1, static_friction=0.1,
                    rolling_friction=0.0)
    one_pair = HertzMindlin((SOY, ACRYLIC), (model().interactions[0],))
    with pytest.raises(ConfigError, match=r"material pair \('soybean_sn29', 'soybean_sn29'\)"):
        one_pair.tables()
    state = ParticleState.spheres([[0, 0, RADIUS]], RADIUS, SOY.density)
    with pytest.raises(UnstableTimestepError, match="exceeds the Rayleigh time"):
        Simulation(model(), state, [floor()], dt=1e-3)
    with pytest.raises(ConfigError, match="unknown rolling model"):
        HertzMindlin((SOY, ACRYLIC), model().interactions, rolling="magic").tables()
    with pytest.raises(ConfigError, match="not in this model"):
        Simulation(model(), state, [Plane((0, 0, 0), (0, 0, 1), "structural_steel")])
    with pytest.raises(ConfigError, match="must be a non-zero finite vector"):
        Plane((0, 0, 0), (0, 0, 0), "acrylic")


def test_blow_up_stops_with_the_step_and_particle_named():
    state = ParticleState.spheres([[0, 0, RADIUS + 1e-4]], RADIUS, SOY.density,
                                  velocity=[[0, 0, -60.0]])
    sim = Simulation(model(), state, [floor()], gravity=(0, 0, 0))
    with pytest.raises(UnstableSimulationError, match=r"step \d+: particle 0 overlaps"):
        sim.run(200)


@pytest.mark.parametrize("runs", [(100,), (41,), (40, 10)])
def test_a_sphere_too_fast_stops_the_run_at_the_step_it_became_so(runs):
    """Free fall at g = 5 m/s / (40.5 dt) with max_speed = 5 m/s: the speed after step s
    (from 0) is (s + 1) g dt, above 5 m/s first after step 40, which is named and not
    counted, whether that step is inside a run, its last, or the first of the next run."""
    state = ParticleState.spheres([[0.0, 0.0, 0.0]], RADIUS, SOY.density)
    dt = Simulation(model(), state, [], gravity=(0, 0, 0)).dt
    sim = Simulation(model(), state, [], gravity=(0, 0, -5.0 / (40.5 * dt)), max_speed=5.0)
    for steps in runs[:-1]:
        sim.run(steps)
    with pytest.raises(UnstableSimulationError,
                       match=r"step 40: particle 0 exceeded max_speed = 5.0 m/s"):
        sim.run(runs[-1])
    assert sim.step == 40


def test_bad_wall_clump_and_run_input_meets_clear_errors():
    from demcal.engine.clumps import ClumpTemplate
    from demcal.geometry.walls import Cylinder, Mesh, Plate

    with pytest.raises(ConfigError, match=r"indices 0\.\.5: must lie in 0\.\.2"):
        Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 5]], "acrylic")
    with pytest.raises(ConfigError, match="Mesh face 0: degenerate triangle"):
        Mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], "acrylic")
    with pytest.raises(ConfigError, match=r"Cylinder radius = -0\.01: must be > 0"):
        Cylinder((0, 0, 0), (0, 0, 1), -0.01, 0.1, "acrylic")
    with pytest.raises(ConfigError, match=r"Plate size\[1\] = 0.0: must be > 0"):
        Plate((0, 0, 0), (0, 0, 1), (1, 0, 0), (0.1, 0.0), "acrylic")
    with pytest.raises(ConfigError, match="every radius must be > 0"):
        ClumpTemplate([[0, 0, 0], [1e-3, 0, 0]], [1e-3, 0.0])
    state = ParticleState.spheres([[0, 0, RADIUS]], RADIUS, SOY.density)
    with pytest.raises(ConfigError, match=r"bounds = .*: need upper > lower"):
        Simulation(model(), state, [floor()], bounds=((0, 0, 0), (1, -1, 1)))
    with pytest.raises(ConfigError, match=r"skin = 5.0: must be in \(0, 2\]"):
        Simulation(model(), state, [floor()], skin=5.0)
    with pytest.raises(ConfigError, match=r"max_wall_candidates = 0: must be an integer >= 1"):
        Simulation(model(), state, [floor()], max_wall_candidates=0)
    with pytest.raises(ConfigError, match=r"gravity at t = 0 s = \[0.0, nan, 0.0\]: must be"):
        Simulation(model(), state, [floor()], gravity=lambda t: (0.0, float("nan"), 0.0))
    sim = Simulation(model(), state, [floor()],
                     gravity=lambda t: (0.0, 0.0, -9.81 if t < 1e-3 else float("inf")))
    with pytest.raises(ConfigError, match=r"gravity at t = 0.00\d+ s = \[0.0, 0.0, inf\]"):
        sim.run(1000)
    assert sim.step > 0  # the steps before the bad value stand
    with pytest.raises(ConfigError, match="wall = 3: must index the 1 walls"):
        sim.set_wall_velocity(3, (0, 0, 1))


def test_a_full_pair_book_grows_without_changing_a_bit():
    """A book with room for 64 pairs grows at the rebuilds (keeping the histories it
    carries) and the run is the same bits as with the roomy default book."""
    runs = []
    for tight in (False, True):
        sim = Simulation(model(mu_s=0.4, mu_r=0.05, rolling="epsd"), random_cluster(), [],
                         gravity=(0, 0, -9.81))
        if tight:
            sim._pairs = sim._pairs._replace(book=pair_book(sim.state.n, 0),
                                             spare=pair_book(sim.state.n, 0))
        sim.run(400)
        runs.append((sim.state.position.copy(), sim.state.angular_velocity.copy(),
                     sim._pairs.book.nbr.size))
    assert runs[1][2] > 64  # it grew
    assert np.array_equal(runs[0][0], runs[1][0])
    assert np.array_equal(runs[0][1], runs[1][1])


def test_fine_mesh_overflows_the_wall_candidates_with_a_clear_error():
    from demcal.geometry.walls import Mesh

    state = ParticleState.spheres([[0, 0, RADIUS]], RADIUS, SOY.density)
    fine = Mesh.cylinder((0, 0, -0.01), 0.5 * RADIUS, 0.02, "acrylic", segments=96)
    sim = Simulation(model(), state, [fine], gravity=(0, 0, 0), max_wall_candidates=8)
    with pytest.raises(UnstableSimulationError, match="max_wall_candidates = 8"):
        sim.run(2)


@pytest.mark.slow
def test_compiling_and_cache_loading_processes_give_the_same_bits(tmp_path):
    """A process that compiles the kernels and one that loads them from numba's cache run
    the same simulation to the same bits (fast-math contraction once broke this)."""
    import os
    import subprocess
    import sys

    script = (  # a small repose test: walls, rolling friction, hundreds of contacts
        "import hashlib\n"
        "from demcal.experiments import ContactParameters, CylinderLiftReposeTest\n"
        "t = CylinderLiftReposeTest(cylinder_height_mm=40.0, lift_speed_m_s=0.05)\n"
        "r = t.run(ContactParameters(restitution=0.45, static_friction=0.35,\n"
        "                            rolling_friction=0.11), seed=406291800)\n"
        "print(hashlib.sha256(r.arrays['position'].tobytes()).hexdigest())\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = [subprocess.run([sys.executable, "-c", script], env=env, cwd=root, text=True,
                          capture_output=True, check=True).stdout.strip() for _ in range(2)]
    assert out[0] == out[1] and len(out[0]) == 64


def test_particle_contacts_name_each_pair_once_with_its_hertz_force():
    """Three spheres in a row along x, each pressed 1 % of R into the next, at rest, without
    gravity or damping (e = 1): two contacts (0, 1) and (1, 2), and the force on the first
    sphere of each is the Hertz force 4/3 E* sqrt(R*) delta^1.5 along -x (at rest the
    step-mean normal force is the plain one)."""
    delta = 0.01 * RADIUS
    x = np.array([0.0, 2 * RADIUS - delta, 4 * RADIUS - 2 * delta])
    state = ParticleState.spheres(np.c_[x, np.zeros(3), np.zeros(3)], RADIUS, SOY.density)
    sim = Simulation(model(e=1.0), state, [], gravity=(0, 0, 0))
    sim.run(1)
    c = sim.particle_contacts()
    assert sorted(zip(c.i.tolist(), c.j.tolist(), strict=True)) == [(0, 1), (1, 2)]
    e_star = sim.tables.e_star[0, 0]
    hertz = 4.0 / 3.0 * e_star * np.sqrt(0.5 * RADIUS) * delta ** 1.5
    assert np.allclose(c.force, [[-hertz, 0.0, 0.0]] * 2, rtol=1e-9, atol=1e-12 * hertz)
    assert sim.contacts() == 2


def test_the_neighbour_list_holds_the_pairs_within_the_skin_and_no_others():
    """Four spheres on the x axis at gaps of 0.1 R, 0.5 R and 0.25 R, the skin 0.3 R: the
    first and last pairs are listed, the middle one (beyond the skin) and the pairs further
    apart are not; two members of one clump are never listed."""
    x = np.cumsum([0.0, 2.1 * RADIUS, 2.5 * RADIUS, 2.25 * RADIUS])
    state = ParticleState.spheres(np.c_[x, np.zeros(4), np.zeros(4)], RADIUS, SOY.density)
    sim = Simulation(model(), state, [], gravity=(0, 0, 0), skin=0.3)
    sim.run(1)
    assert sim.neighbour_pairs() == 2 and sim.contacts() == 0
    pair = ClumpTemplate([[0, 0, 0], [1.5 * RADIUS, 0, 0]], [RADIUS, RADIUS])
    clumps = ParticleState.clumped(pair, [[0, 0, 0], [3.6 * RADIUS, 0, 0]], SOY.density)
    sim = Simulation(model(), clumps, [], gravity=(0, 0, 0), skin=0.3)
    sim.run(1)
    assert sim.neighbour_pairs() == 1  # the facing members, 0.1 R apart


def test_an_edit_of_any_engine_file_reaches_kernels_cached_before_it(tmp_path):
    """numba keys a cached function to its own file, but a kernel freezes the constants and
    inlines the functions of the engine's other files. The engine's cache is keyed to all of
    its sources: a kernel of ``integrate.py`` compiled and cached, then ``layout.py``'s
    TOO_FAST flag edited in a copy of the package, and a new process reports the new flag
    (numba's own key would load the stale code and report the old one)."""
    import os
    import re
    import shutil
    import subprocess
    import sys

    import demcal

    src = tmp_path / "src"
    shutil.copytree(os.path.dirname(demcal.__file__), src / "demcal",
                    ignore=shutil.ignore_patterns("__pycache__"))
    script = ("import numpy as np\n"
              "from demcal.engine.integrate import bad_sphere\n"
              "flags = np.zeros(3, np.int64)\n"
              "bad_sphere(np.array([[1e3, 0.0, 0.0]]), np.zeros((1, 3)), np.array([-1]), 1.0,\n"
              "           flags)\n"
              "print(flags[0])\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(src)}

    def flag() -> int:
        return int(subprocess.run([sys.executable, "-c", script], env=env, cwd=tmp_path,
                                  text=True, capture_output=True, check=True).stdout)

    assert flag() == layout.TOO_FAST
    assert flag() == layout.TOO_FAST  # loaded from the cache
    path = src / "demcal" / "engine" / "layout.py"
    text, count = re.subn(r"^TOO_FAST = \d+$", "TOO_FAST = 77", path.read_text(), flags=re.M)
    assert count == 1
    path.write_text(text)
    assert flag() == 77
    assert len(list((tmp_path / "cache").glob("demcal-engine-*"))) == 2


def test_a_rebuild_carries_each_history_to_its_own_pair_when_the_partners_swap_places():
    """Sphere 0 touches spheres 1 and 2, one on each side along x. A rebuild lists a
    sphere's partners cell by cell, so swapping 1 and 2 swaps their places in sphere 0's
    list: each pair's history (nine numbers written here, not computed) must follow its
    pair to its new slot, a pair that did not touch must start from none, and a pair new to
    the list too."""
    skin = 0.3 * RADIUS
    grid = CellGrid(2.0 * RADIUS, np.zeros(64, np.int64), np.zeros(4, np.int64), np.zeros(7))
    body = np.full(4, layout.FREE, np.int64)
    rad = np.full(4, RADIUS)
    far = [0.0, 5.0 * RADIUS, 0.0]  # sphere 3, within reach of nobody at first

    def book(pos, old):
        return build_neighbours(np.array(pos), rad, body, skin, grid, old, pair_book(4))

    a = [[0.0, 0.0, 0.0], [-1.95 * RADIUS, 0.0, 0.0], [1.95 * RADIUS, 0.0, 0.0], far]
    before = book(a, pair_book(4))
    slots = before.start[-1]
    listed = [(int(before.owner[q]), int(before.nbr[q])) for q in range(slots)]
    assert listed == [(0, 1), (0, 2)]
    history = {(0, 1): np.arange(1.0, 10.0), (0, 2): -np.arange(1.0, 10.0)}
    for q, pair in enumerate(listed):
        before.hist[:, q] = history[pair]
        before.touch[q] = True
    b = [a[0], a[2], a[1], [0.0, 1.95 * RADIUS, 0.0]]  # 1 and 2 swapped; 3 moves in
    after = book(b, before)
    listed = [(int(after.owner[q]), int(after.nbr[q])) for q in range(after.start[-1])]
    assert sorted(listed) == [(0, 1), (0, 2), (0, 3)]
    assert listed.index((0, 2)) < listed.index((0, 1))  # swapped
    for q, pair in enumerate(listed):
        if pair in history:
            assert after.touch[q] and np.array_equal(after.hist[:, q], history[pair]), pair
        else:
            assert not after.touch[q], pair
    before.touch[0] = False  # (0, 1) no longer touching: its history is not carried
    after = book(b, before)
    q01 = [(int(after.owner[q]), int(after.nbr[q])) for q in range(3)].index((0, 1))
    assert not after.touch[q01]
