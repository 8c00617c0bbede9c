"""The DEM engine: numba kernels over flat arrays (``kernels``), the particle arrays
(``state``: spheres and rigid ``clumps``), seeded ``insertion`` and ``Simulation``, which owns
model, state and walls and runs compiled chunks of steps.
"""
