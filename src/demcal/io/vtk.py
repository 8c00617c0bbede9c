"""Snapshots for ParaView: particles as VTK points (.vtu) with radius, velocity, angular
velocity, material and clump id, walls as triangle surfaces (.vtu), and a .pvd time series of
each. Files are written by meshio (a maintained mesh I/O library, which also reads them
back); the .pvd index, a few lines of XML meshio does not write, is written here.

In ParaView: open particles.pvd, apply "Glyph" (sphere, scale by ``radius``, factor 2) or the
"Point Gaussian" representation with ``radius`` as the scale array; open walls.pvd beside it.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from demcal.engine import layout
from demcal.files import write_atomic

CYLINDER_SEGMENTS = 48


class VtkSeries:
    """An observer writing OUT/particles_NNNNN.vtu, walls_NNNNN.vtu and their .pvd index.

    Attach ``(every, series)`` as an experiment observer (or ``sim.add_observer(every,
    series)``); an experiment that runs several simulations in turn (the repose test's fill
    rounds, then the lift) gets one continuous series: the time of a new simulation is
    counted on from the end of the previous one. The .pvd files are rewritten after every
    frame, so a run that fails keeps every frame written before it.
    """

    def __init__(self, out: str | Path, plane_size: float | None = None):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.plane_size = plane_size
        self.frames: list[tuple[float, str, str]] = []
        self._sim = None
        self._offset = 0.0
        self._last = 0.0

    def __call__(self, sim) -> None:
        if sim is not self._sim:
            if self._sim is not None:
                self._offset = self._last
            self._sim = sim
        t = self._offset + sim.time
        self._last = t
        k = len(self.frames)
        pname, wname = f"particles_{k:05d}.vtu", f"walls_{k:05d}.vtu"
        write_particles(self.out / pname, sim.state)
        write_walls(self.out / wname, *sim.wall_geometry(), plane_size=self._plane(sim))
        self.frames.append((t, pname, wname))
        _write_pvd(self.out / "particles.pvd", [(t, p) for t, p, _ in self.frames])
        _write_pvd(self.out / "walls.pvd", [(t, w) for t, _, w in self.frames])

    def _plane(self, sim) -> float:
        """Side of the square drawn for an infinite plane: given, or 1.5 x the particles'
        extent (at least 0.1 m)."""
        if self.plane_size is not None:
            return self.plane_size
        pos = sim.state.position[~sim.state.removed]
        span = float(np.ptp(pos, axis=0).max()) if len(pos) else 0.0
        return max(1.5 * span, 0.1)


def write_particles(path: str | Path, state) -> None:
    """One snapshot of the spheres still in the simulation as VTK points."""
    keep = ~state.removed
    n = int(keep.sum())
    meshio.write(str(path), meshio.Mesh(
        state.position[keep], [("vertex", np.arange(n).reshape(-1, 1))],
        point_data={"radius": state.radius[keep], "velocity": state.velocity[keep],
                    "angular_velocity": state.angular_velocity[keep],
                    "material": state.material_type[keep].astype(np.int32),
                    "clump": state.body[keep].astype(np.int32),
                    "id": np.flatnonzero(keep).astype(np.int32)}), file_format="vtu")


def write_walls(path: str | Path, kind: np.ndarray, geom: np.ndarray, group: np.ndarray,
                plane_size: float = 0.1) -> None:
    """Wall elements (kernel rows, at their current position) as one triangle surface with
    the wall index per triangle as cell data ``wall``."""
    points, faces, walls = [], [], []
    base = 0
    for k, g, w in zip(kind, geom, group, strict=True):
        v, f = _triangulate(int(k), g, plane_size)
        points.append(v)
        faces.append(f + base)
        walls.append(np.full(len(f), int(w), dtype=np.int32))
        base += len(v)
    if not points:
        points, faces, walls = [np.zeros((0, 3))], [np.zeros((0, 3), int)], [np.zeros(0, int)]
    meshio.write(str(path), meshio.Mesh(np.concatenate(points),
                                        [("triangle", np.concatenate(faces))],
                                        cell_data={"wall": [np.concatenate(walls)]}),
                 file_format="vtu")


def _triangulate(kind: int, g: np.ndarray, plane_size: float):
    """(vertices, triangles) of one wall element; see ``demcal.engine.layout`` for rows."""
    if kind == layout.TRIANGLE:
        return g[:9].reshape(3, 3), np.array([[0, 1, 2]])
    if kind in (layout.PLANE, layout.PLATE):
        centre, normal = g[0:3], g[3:6]
        if kind == layout.PLATE:
            u, hu, hv = g[6:9], g[9], g[10]
        else:
            u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
            u /= np.linalg.norm(u)
            hu = hv = 0.5 * plane_size
        v = np.cross(normal, u)
        corners = [centre + a * hu * u + b * hv * v for a, b in
                   ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return np.array(corners), np.array([[0, 1, 2], [0, 2, 3]])
    if kind == layout.CYLINDER:
        base, axis, radius, height = g[0:3], g[3:6], g[6], g[7]
        u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(axis, u)
        a = 2 * math.pi * np.arange(CYLINDER_SEGMENTS) / CYLINDER_SEGMENTS
        ring = base + radius * (np.outer(np.cos(a), u) + np.outer(np.sin(a), v))
        verts = np.concatenate([ring, ring + height * axis])
        k = np.arange(CYLINDER_SEGMENTS)
        nxt = (k + 1) % CYLINDER_SEGMENTS
        m = CYLINDER_SEGMENTS
        return verts, np.concatenate([np.column_stack([k, nxt, k + m]),
                                      np.column_stack([nxt, nxt + m, k + m])])
    raise ValueError(f"wall element kind {kind}: unknown")


def _write_pvd(path: Path, frames: list[tuple[float, str]]) -> None:
    rows = "\n".join(f'    <DataSet timestep="{t:.9g}" part="0" file={quoteattr(name)}/>'
                     for t, name in frames)
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
    write_atomic(path, text)


def read_pvd(path: str | Path) -> list[tuple[float, Path]]:
    """(time, file) of each frame of a .pvd series."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file"))
            for d in root.iter("DataSet")]
