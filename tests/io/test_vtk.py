"""VTK snapshots: particles and walls read back (with meshio) where the simulation had them,
a moving wall moved, the .pvd series in time order across several simulations."""

import meshio
import numpy as np

from demcal.engine.simulation import Simulation
from demcal.engine.state import ParticleState
from demcal.geometry.walls import Cylinder, Mesh, Plane, Plate
from demcal.io.vtk import VtkSeries, read_pvd
from tests.engine_cases import RADIUS, model


def _sim():
    pos = np.array([[0.0, 0.0, 0.02], [0.0, 0.0, 0.04], [0.01, 0.0, 0.03]])
    state = ParticleState.spheres(pos, np.full(3, RADIUS), 1252.0)
    walls = [Plane((0, 0, 0), (0, 0, 1), "acrylic"),
             Plate((0, 0, 0.1), (0, 0, 1), (1, 0, 0), (0.04, 0.02), "acrylic"),
             Cylinder((0, 0, 0), (0, 0, 1), 0.03, 0.05, "acrylic", velocity=(0, 0, 0.5)),
             Mesh.rectangle((0, 0, -0.01), (0.05, 0.05), "acrylic")]
    return Simulation(model(), state, walls)


def test_snapshots_read_back_as_written(tmp_path):
    sim = _sim()
    series = VtkSeries(tmp_path)
    sim.add_observer(500, series)
    sim.run(1500)
    frames = read_pvd(tmp_path / "particles.pvd")
    assert [round(t / sim.dt) for t, _ in frames] == [500, 1000, 1500]
    last = meshio.read(frames[-1][1])
    np.testing.assert_array_equal(last.points, sim.state.position)
    np.testing.assert_array_equal(last.point_data["velocity"], sim.state.velocity)
    np.testing.assert_array_equal(last.point_data["radius"], sim.state.radius)
    assert set(last.point_data) >= {"angular_velocity", "material", "clump", "id"}
    walls = meshio.read(read_pvd(tmp_path / "walls.pvd")[-1][1])
    wall_of = walls.cell_data["wall"][0]
    tri = walls.points[walls.cells_dict["triangle"]]
    plate = tri[wall_of == 1].reshape(-1, 3)
    np.testing.assert_allclose(np.ptp(plate, axis=0), [0.04, 0.02, 0.0], atol=1e-15)
    cylinder = tri[wall_of == 2].reshape(-1, 3)
    lifted = 0.5 * sim.time  # the cylinder moved up with its velocity
    np.testing.assert_allclose(cylinder[:, 2].min(), lifted, rtol=1e-9)
    np.testing.assert_allclose(np.hypot(cylinder[:, 0], cylinder[:, 1]), 0.03, rtol=1e-12)
    mesh = tri[wall_of == 3].reshape(-1, 3)
    np.testing.assert_allclose(mesh[:, 2], -0.01)


def test_one_series_over_several_simulations(tmp_path):
    series = VtkSeries(tmp_path)
    for _ in range(2):
        sim = _sim()
        sim.add_observer(400, series)
        sim.run(800)
    times = [t for t, _ in read_pvd(tmp_path / "walls.pvd")]
    assert len(times) == 4 and np.all(np.diff(times) > 0)
    np.testing.assert_allclose(times[-1], 2 * 800 * sim.dt)
