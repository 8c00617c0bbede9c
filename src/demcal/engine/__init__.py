"""The DEM engine: spheres and rigid clumps with Hertz-Mindlin contacts among themselves and
with walls, advanced by compiled velocity-Verlet steps.

Public API
----------
Simulation
    Owns the contact model, the particles and the walls; ``run(steps)``, ``run_until``,
    ``settle``, ``set_wall_velocity``; contacts and wall forces.
ParticleState
    The particles' arrays (spheres, and clumps of spheres as rigid bodies).
ClumpTemplate
    Spheres glued into one body: mass properties in its body frame.
insert_spheres, Box, CylinderRegion, SizeDistribution
    Seeded random non-overlapping insertion of sized spheres into a region.
Observer, Contacts
    A callback every n steps; the contacts of the latest step.
UnstableSimulationError, UnstableTimestepError
    A run that blew up; a time step above the Rayleigh time.
warm_up
    Compile the step loops of the kinds of run ahead of the runs (``demcal engine
    warm-up``); a run compiles its own loop on first use otherwise.

The kernels live in modules by role (``layout``: constants and array layouts; ``contact_law``;
``pairs``; ``wall_contacts``; ``integrate``; ``steps``: the compiled loop; ``jit``: the numba
flags, the cache and the compile clock; ``warm``: the kinds of run). Names are imported on
first use, so that ``demcal.engine.layout`` can be read without compiling anything.
"""

from demcal.lazy import lazy_exports

_EXPORTS = {
    "Simulation": "simulation", "Observer": "simulation", "Contacts": "simulation",
    "UnstableSimulationError": "simulation", "UnstableTimestepError": "simulation",
    "ParticleState": "state", "ClumpTemplate": "clumps",
    "insert_spheres": "insertion", "Box": "insertion", "CylinderRegion": "insertion",
    "SizeDistribution": "insertion", "warm_up": "warm",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
