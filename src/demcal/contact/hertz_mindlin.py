"""Hertz-Mindlin (no-slip) contact with rolling resistance, as per-type-pair tables.

Symbols (per contact of bodies 1, 2; walls have infinite radius and mass):

- E* = 1 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2),  G* = 1 / ((2 - nu1)/G1 + (2 - nu2)/G2)
- R* = R1 R2 / (R1 + R2),  m* = m1 m2 / (m1 + m2)
- normal:     F_n = 4/3 E* sqrt(R*) delta^1.5,  S_n = 2 E* sqrt(R* delta)
- tangential: S_t = 8 G* sqrt(R* delta), F_t = -S_t xi (xi the accumulated tangential
              displacement, kept in the current tangent plane), |F_t| <= mu_s |F_n|
- damping:    F^d = -2 sqrt(5/6) beta sqrt(S m*) v_rel, beta = ln e / sqrt(ln^2 e + pi^2)

This is EDEM's Hertz-Mindlin (no slip) model (EDEM 2.6 Theory Reference Guide; Mindlin &
Deresiewicz 1953; Tsuji et al. 1992 for the damping). Rolling laws: ``demcal.contact.rolling``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from demcal.contact.rolling import rolling_law
from demcal.errors import ConfigError
from demcal.materials.records import Interaction, Material, pair_key


def damping_beta(restitution: float) -> float:
    """The damping ratio -beta = -ln e / sqrt(ln^2 e + pi^2) (positive; 0 for e = 1)."""
    if not 0.0 < restitution <= 1.0:
        raise ConfigError(f"restitution = {restitution}: must be in (0, 1]")
    ln_e = math.log(restitution)
    return -ln_e / math.sqrt(ln_e**2 + math.pi**2)


def effective_youngs(a: Material, b: Material) -> float:
    return 1.0 / ((1 - a.poisson_ratio**2) / a.youngs_modulus
                  + (1 - b.poisson_ratio**2) / b.youngs_modulus)


def effective_shear(a: Material, b: Material) -> float:
    return 1.0 / ((2 - a.poisson_ratio) / a.shear_modulus
                  + (2 - b.poisson_ratio) / b.shear_modulus)


@dataclass(frozen=True)
class PairTables:
    """(n_types, n_types) arrays the kernels read; types index ``materials``."""

    materials: tuple[str, ...]
    e_star: np.ndarray
    g_star: np.ndarray
    beta: np.ndarray  # positive damping ratio
    static_friction: np.ndarray
    rolling_friction: np.ndarray
    rolling_model: int
    rolling_damping: float  # epsd dashpot ratio eta_r

    def type_of(self, name: str) -> int:
        try:
            return self.materials.index(name)
        except ValueError:
            raise ConfigError(f"material {name!r} is not in this model "
                              f"(has: {', '.join(self.materials)})") from None


@dataclass(frozen=True)
class HertzMindlin:
    """The contact model of a simulation: materials, their pair parameters, rolling law.

    ``interactions`` must hold every pair of ``materials`` that can touch (walls do not touch
    walls); a missing pair is a ``ConfigError`` naming it.
    """

    materials: tuple[Material, ...]
    interactions: tuple[Interaction, ...]
    rolling: str = "standard"
    # epsd's viscous ratio eta_r; 0.3 is the value Ai et al. (2011) recommend and use
    rolling_damping: float = 0.3

    def tables(self) -> PairTables:
        law = rolling_law(self.rolling)  # the built-in engine's tables
        if not 0.0 <= self.rolling_damping <= 1.0:
            raise ConfigError(f"rolling_damping = {self.rolling_damping}: must be in [0, 1] "
                              "(the epsd dashpot ratio eta_r)")
        names = tuple(m.name for m in self.materials)
        if len(set(names)) != len(names):
            raise ConfigError(f"materials {names}: each material may appear once")
        by_pair = {i.materials: i for i in self.interactions}
        n = len(names)
        shape = (n, n)
        e_star, g_star, beta, mu_s, mu_r = (np.zeros(shape) for _ in range(5))
        for i, a in enumerate(self.materials):
            for j, b in enumerate(self.materials):
                e_star[i, j] = effective_youngs(a, b)
                g_star[i, j] = effective_shear(a, b)
                if a.kind == "wall" and b.kind == "wall":
                    continue
                key = pair_key(a.name, b.name)
                if key not in by_pair:
                    raise ConfigError(f"material pair {key}: no interaction given "
                                      "(restitution, static and rolling friction are needed)")
                inter = by_pair[key]
                beta[i, j] = damping_beta(inter.restitution)
                mu_s[i, j] = inter.static_friction
                mu_r[i, j] = inter.rolling_friction
        return PairTables(names, e_star, g_star, beta, mu_s, mu_r, law.kernel,
                          float(self.rolling_damping))


def rayleigh_time_step(radius: float, density: float, shear_modulus: float,
                       poisson_ratio: float) -> float:
    """Rayleigh time pi R sqrt(rho / G) / (0.1631 nu + 0.8766) [s] of a sphere."""
    return (math.pi * radius * math.sqrt(density / shear_modulus)
            / (0.1631 * poisson_ratio + 0.8766))


def hertz_contact_time(m_eff: float, r_eff: float, e_star: float, speed: float) -> float:
    """Duration of an elastic Hertz impact, 2.868 (m*^2 / (R* E*^2 v))^(1/5) [s]."""
    return 2.868 * (m_eff**2 / (r_eff * e_star**2 * speed)) ** 0.2
