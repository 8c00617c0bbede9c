"""Random non-overlapping insertion: inside the region, no overlaps, seeded, sizes."""

import numpy as np
import pytest

from demcal.engine.insertion import Box, CylinderRegion, SizeDistribution, insert_spheres
from demcal.errors import ConfigError

D = 7.12e-3


def _gaps(pos, rad):
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2) - (rad[:, None] + rad[None])
    np.fill_diagonal(d, np.inf)
    return d


def test_box_insertion_places_the_count_inside_without_overlaps():
    box = Box((0, 0, 0), (0.06, 0.05, 0.04))
    pos, rad = insert_spheres(box, SizeDistribution.normal(D, 0.3e-3, clip=2), 150, seed=4)
    assert len(pos) == 150
    assert _gaps(pos, rad).min() >= 0
    assert np.all(pos - rad[:, None] >= 0) and np.all(pos + rad[:, None] <= box.upper)
    assert np.all(np.abs(2 * rad - D) <= 2 * 0.3e-3 + 1e-15)


def test_cylinder_fill_stops_when_full_and_keeps_inside():
    cyl = CylinderRegion((0.01, -0.02, 0.005), 0.02, 0.12)
    pos, rad = insert_spheres(cyl, SizeDistribution.constant(D), None, seed=1)
    assert _gaps(pos, rad).min() >= 0
    r_axis = np.hypot(pos[:, 0] - 0.01, pos[:, 1] + 0.02)
    assert np.all(r_axis + rad <= 0.02 + 1e-12)
    assert np.all(pos[:, 2] - rad >= 0.005) and np.all(pos[:, 2] + rad <= 0.125 + 1e-12)
    fraction = (4 / 3 * np.pi * rad**3).sum() / (np.pi * 0.02**2 * 0.12)
    # random sequential addition jams near 0.38 in bulk, lower against walls
    assert 0.2 < fraction < 0.4


def test_same_seed_same_bits_other_seed_other_particles():
    box = Box((0, 0, 0), (0.05, 0.05, 0.05))
    sizes = SizeDistribution.normal(D, 0.2e-3)
    a = insert_spheres(box, sizes, 80, seed=7)
    b = insert_spheres(box, sizes, 80, seed=7)
    c = insert_spheres(box, sizes, 80, seed=8)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_insertion_avoids_existing_spheres_and_uses_measured_sizes():
    box = Box((0, 0, 0), (0.05, 0.05, 0.05))
    old = insert_spheres(box, SizeDistribution.constant(D), 40, seed=1)
    measured = SizeDistribution.measured([6.9e-3, 7.1e-3, 7.4e-3])
    pos, rad = insert_spheres(box, measured, 40, seed=2, avoid=old)
    assert set(np.round(2 * rad, 6)) <= {6.9e-3, 7.1e-3, 7.4e-3}
    allp, allr = np.concatenate([old[0], pos]), np.concatenate([old[1], rad])
    assert _gaps(allp, allr).min() >= 0


def test_bad_insertion_input_meets_clear_errors():
    with pytest.raises(ConfigError, match="diameters must stay positive"):
        SizeDistribution.normal(1e-3, 1e-3, clip=2)
    with pytest.raises(ConfigError, match="every one > 0"):
        SizeDistribution.measured([7e-3, -1])
    with pytest.raises(ConfigError, match="need upper > lower"):
        Box((0, 0, 0), (0.1, -0.1, 0.1))
    with pytest.raises(ConfigError, match="does not fit in the region"):
        insert_spheres(Box((0, 0, 0), (0.005, 0.1, 0.1)), SizeDistribution.constant(D), 3, 1)
    with pytest.raises(ConfigError, match="insertion count = -1"):
        insert_spheres(Box((0, 0, 0), (0.1, 0.1, 0.1)), SizeDistribution.constant(D), -1, 1)
