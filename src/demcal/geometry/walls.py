"""Walls the particles touch: planes, rectangular plates, open cylinders and triangle meshes.

Each wall has a material (a name in the contact model) and a translational velocity:
a constant vector or a function of time ``v(t) -> (3,)`` [m/s]. A wall hands the kernels
its elements (rows of ``demcal.engine.kernels`` kinds); one wall is one ``group`` there,
so the force on it can be read back.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from demcal.engine import layout
from demcal.errors import ConfigError

Velocity = tuple[float, float, float] | Callable[[float], object]


def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(3)
    length = float(np.linalg.norm(v))
    if not np.isfinite(length) or length == 0.0:
        raise ConfigError(f"{what} = {v.tolist()}: must be a non-zero finite vector")
    return v / length


def _point(p, what: str) -> np.ndarray:
    p = np.asarray(p, dtype=float).reshape(3)
    if not np.all(np.isfinite(p)):
        raise ConfigError(f"{what} = {p.tolist()}: every coordinate must be finite")
    return p


def _positive(x, what: str) -> float:
    x = float(x)
    if not (np.isfinite(x) and x > 0):
        raise ConfigError(f"{what} = {x}: must be > 0")
    return x


class Wall:
    """Common part of the walls: material and prescribed translational velocity."""

    material: str
    velocity: Velocity

    def velocity_at(self, t: float, velocity: Velocity | None = None) -> np.ndarray:
        """The velocity [m/s] at time ``t``: of this wall, or ``velocity`` if given."""
        velocity = self.velocity if velocity is None else velocity
        v = velocity(t) if callable(velocity) else velocity
        v = np.asarray(v, dtype=float).reshape(3)
        if not np.all(np.isfinite(v)):
            raise ConfigError(f"{type(self).__name__} velocity at t = {t:g} s: {v.tolist()} "
                              "is not finite")
        return v

    def elements(self) -> tuple[np.ndarray, np.ndarray]:
        """(kinds (E,), geometry rows (E, GEOM)) for the layout."""
        raise NotImplementedError


def _rows(kind: int, *values) -> tuple[np.ndarray, np.ndarray]:
    row = np.zeros((1, layout.GEOM))
    flat = np.concatenate([np.atleast_1d(np.asarray(v, dtype=float)) for v in values])
    row[0, :flat.size] = flat
    return np.array([kind], dtype=np.int64), row


@dataclass
class Plane(Wall):
    """An infinite plane through ``point`` [m] with unit ``normal`` pointing to the particles;
    particles behind it are pushed out too (a half-space)."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    material: str
    velocity: Velocity = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.point = tuple(_point(self.point, "Plane point"))
        self.normal = tuple(_unit(self.normal, "Plane normal"))

    def elements(self):
        return _rows(layout.PLANE, self.point, self.normal)


@dataclass
class Plate(Wall):
    """A finite rectangle of ``size`` (along ``axis``, across it) [m] centred on ``center``,
    touching particles on both faces and at its edges."""

    center: tuple[float, float, float]
    normal: tuple[float, float, float]
    axis: tuple[float, float, float]
    size: tuple[float, float]
    material: str
    velocity: Velocity = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.center = tuple(_point(self.center, "Plate center"))
        n = _unit(self.normal, "Plate normal")
        u = np.asarray(self.axis, dtype=float) - np.dot(self.axis, n) * n
        self.normal, self.axis = tuple(n), tuple(_unit(u, "Plate axis (normal part removed)"))
        self.size = (_positive(self.size[0], "Plate size[0]"),
                     _positive(self.size[1], "Plate size[1]"))

    def elements(self):
        return _rows(layout.PLATE, self.center, self.normal, self.axis,
                     0.5 * self.size[0], 0.5 * self.size[1])


@dataclass
class Cylinder(Wall):
    """An open cylindrical shell of ``radius`` and ``height`` [m] rising along ``axis`` from
    ``base`` (the centre of its bottom rim); particles touch it inside, outside and at the
    rims."""

    base: tuple[float, float, float]
    axis: tuple[float, float, float]
    radius: float
    height: float
    material: str
    velocity: Velocity = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        self.base = tuple(_point(self.base, "Cylinder base"))
        self.axis = tuple(_unit(self.axis, "Cylinder axis"))
        self.radius = _positive(self.radius, "Cylinder radius")
        self.height = _positive(self.height, "Cylinder height")

    def elements(self):
        return _rows(layout.CYLINDER, self.base, self.axis, self.radius, self.height)


@dataclass
class Mesh(Wall):
    """A triangle mesh: ``vertices`` (V, 3) [m], ``faces`` (F, 3) vertex indices; both sides
    of every triangle touch particles."""

    vertices: np.ndarray
    faces: np.ndarray
    material: str
    velocity: Velocity = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        f = np.asarray(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)):
            raise ConfigError(f"Mesh vertices: shape {v.shape}: must be finite (V, 3)")
        if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0:
            raise ConfigError(f"Mesh faces: shape {f.shape}: must be (F, 3), F >= 1")
        if f.min() < 0 or f.max() >= v.shape[0]:
            raise ConfigError(f"Mesh faces: indices {f.min()}..{f.max()}: must lie in "
                              f"0..{v.shape[0] - 1}")
        tri = v[f]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                    axis=1)
        if np.any(area <= 1e-12 * max(np.ptp(v, axis=0).max(), 1e-300) ** 2):
            bad = int(np.argmin(area))
            raise ConfigError(f"Mesh face {bad}: degenerate triangle (area {area[bad]:.3g} m^2)")
        self.vertices, self.faces = v, f

    @classmethod
    def from_stl(cls, path: str | Path, material: str, scale: float = 1.0,
                 offset=(0.0, 0.0, 0.0), velocity: Velocity = (0.0, 0.0, 0.0)) -> Mesh:
        """Read an ASCII or binary STL (``scale`` converts its unit to metres: 1e-3 for mm)."""
        from stl import mesh as stl_mesh  # numpy-stl: reads both STL flavours

        path = Path(path)
        try:
            data = stl_mesh.Mesh.from_file(str(path))
        except (OSError, ValueError, AssertionError, RuntimeError) as exc:
            raise ConfigError(f"{path}: not a readable STL file ({exc})") from None
        tri = data.vectors.reshape(-1, 3).astype(float) * scale + np.asarray(offset, float)
        vertices, faces = np.unique(tri, axis=0, return_inverse=True)
        return cls(vertices, faces.reshape(-1, 3), material, velocity)

    def to_stl(self, path: str | Path, ascii: bool = False) -> None:
        """Write a binary STL, or an ASCII one (the flavour LIGGGHTS reads)."""
        from stl import Mode
        from stl import mesh as stl_mesh

        data = stl_mesh.Mesh(np.zeros(self.faces.shape[0], dtype=stl_mesh.Mesh.dtype))
        data.vectors[:] = self.vertices[self.faces]
        data.save(str(path), mode=Mode.ASCII if ascii else Mode.BINARY)

    @classmethod
    def cylinder(cls, base, radius: float, height: float, material: str, segments: int = 48,
                 velocity: Velocity = (0.0, 0.0, 0.0)) -> Mesh:
        """The lateral surface of a vertical cylinder as ``segments`` x 2 triangles."""
        return cls._ring_band(base, radius, radius, height, material, segments, velocity)

    @classmethod
    def annulus(cls, center, inner: float, outer: float, material: str, segments: int = 96,
                velocity: Velocity = (0.0, 0.0, 0.0)) -> Mesh:
        """A horizontal ring from radius ``inner`` to ``outer`` [m] about ``center``: a flat
        bottom with a circular orifice, as ``segments`` x 2 triangles (the inner polygon's
        area is that of the circle to sin(2 pi / n) n / (2 pi): 0.9993 at 96)."""
        if not 0 < inner < outer:
            raise ConfigError(f"Mesh.annulus: radii {inner:g} and {outer:g} m: need "
                              "0 < inner < outer")
        return cls._ring_band(center, inner, outer, 0.0, material, segments, velocity)

    @classmethod
    def frustum(cls, base, bottom: float, top: float, height: float, material: str,
                segments: int = 96, velocity: Velocity = (0.0, 0.0, 0.0)) -> Mesh:
        """The lateral surface of a vertical cone frustum rising ``height`` [m] from radius
        ``bottom`` at ``base`` to ``top``: a conical hopper whose orifice is the bottom
        circle."""
        if not (bottom > 0 and top > 0 and height > 0):
            raise ConfigError(f"Mesh.frustum: radii {bottom:g}, {top:g} and height "
                              f"{height:g} m: must be > 0")
        return cls._ring_band(base, bottom, top, height, material, segments, velocity)

    @classmethod
    def _ring_band(cls, base, r0: float, r1: float, rise: float, material: str,
                   segments: int, velocity: Velocity) -> Mesh:
        """Triangles between a circle of radius ``r0`` at ``base`` and one of ``r1`` at
        ``rise`` above it (a ring when ``rise`` is 0)."""
        if segments < 3:
            raise ConfigError(f"segments = {segments}: need at least 3")
        a = 2 * np.pi * np.arange(segments) / segments
        circle = np.column_stack([np.cos(a), np.sin(a), np.zeros(segments)])
        vertices = np.concatenate([r0 * circle, r1 * circle + np.array([0.0, 0.0, rise])])
        k = np.arange(segments)
        nxt = (k + 1) % segments
        faces = np.concatenate([np.column_stack([k, nxt, k + segments]),
                                np.column_stack([nxt, nxt + segments, k + segments])])
        return cls(vertices + np.asarray(base, float), faces, material, velocity)

    @classmethod
    def rectangle(cls, center, size, material: str,
                  velocity: Velocity = (0.0, 0.0, 0.0)) -> Mesh:
        """A horizontal rectangle of ``size`` (x, y) [m] as two triangles."""
        hx, hy = 0.5 * size[0], 0.5 * size[1]
        corners = np.array([[-hx, -hy, 0], [hx, -hy, 0], [hx, hy, 0], [-hx, hy, 0]])
        return cls(corners + np.asarray(center, float), np.array([[0, 1, 2], [0, 2, 3]]),
                   material, velocity)

    def elements(self):
        tri = self.vertices[self.faces].reshape(-1, 9)
        rows = np.zeros((tri.shape[0], layout.GEOM))
        rows[:, :9] = tri
        normal = np.cross(tri[:, 3:6] - tri[:, :3], tri[:, 6:9] - tri[:, :3])
        norm = np.linalg.norm(normal, axis=1, keepdims=True)
        # unit normals (0 for a degenerate face: the kernels then skip their plane test)
        n = np.divide(normal, norm, out=np.zeros_like(normal), where=norm > 0)
        rows[:, 9:12] = n
        # the edges' in-plane normals towards the inside (the kernels' face test)
        a, b, c = tri[:, :3], tri[:, 3:6], tri[:, 6:9]
        rows[:, 12:15] = np.cross(n, b - a)
        rows[:, 15:18] = np.cross(n, c - b)
        rows[:, 18:21] = np.cross(n, a - c)
        return np.full(tri.shape[0], layout.TRIANGLE, dtype=np.int64), rows
