"""Contact laws as data: the Hertz-Mindlin no-slip model with rolling resistance, as the
(n_types, n_types) tables the engine's kernels read (one compilation serves every parameter
set), and the rolling-resistance laws in one registry.

Public API
----------
HertzMindlin
    Materials, their pair interactions and the rolling law; ``tables()`` -> ``PairTables``.
PairTables
    E*, G*, beta, mu_s, mu_r per material pair, the rolling law's kernel id, eta_r.
damping_beta, effective_youngs, effective_shear
    beta from the restitution; E* and G* of a material pair.
rayleigh_time_step, hertz_contact_time
    A sphere's Rayleigh time; the duration of an elastic Hertz impact.
RollingLaw, ROLLING_LAWS, DEFAULT_ROLLING, laws_for, rolling_law
    The rolling laws (standard, cdt_relative, epsd, epsd2): kernel id, LIGGGHTS name,
    revision, the engines that run each; each engine's default.
"""

from demcal.contact.hertz_mindlin import (
    HertzMindlin,
    PairTables,
    damping_beta,
    effective_shear,
    effective_youngs,
    hertz_contact_time,
    rayleigh_time_step,
)
from demcal.contact.rolling import DEFAULT_ROLLING, ROLLING_LAWS, RollingLaw, laws_for, rolling_law

__all__ = ["DEFAULT_ROLLING", "ROLLING_LAWS", "HertzMindlin", "PairTables", "RollingLaw",
           "damping_beta", "effective_shear", "effective_youngs", "hertz_contact_time",
           "laws_for", "rayleigh_time_step", "rolling_law"]
