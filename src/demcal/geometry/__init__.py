"""Walls: each a material, a shape and a velocity (a constant vector or a function of time);
``elements()`` hands the engine its rows (``demcal.engine.layout`` documents them).

Public API
----------
Wall
    The base: ``material``, ``velocity``, ``velocity_at(t)``, ``elements()``.
Plane
    An infinite half-space: a point and the normal towards the particles.
Plate
    A finite rectangle: centre, normal, in-plane axis, sizes.
Cylinder
    An open thin shell: base centre, axis, radius, height.
Mesh
    Triangles (two-sided): from arrays, ``Mesh.from_stl``, ``Mesh.rectangle``,
    ``Mesh.cylinder``; ``to_stl``.
"""

from demcal.geometry.walls import Cylinder, Mesh, Plane, Plate, Wall

__all__ = ["Cylinder", "Mesh", "Plane", "Plate", "Wall"]
