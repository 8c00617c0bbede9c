"""The rolling-resistance laws, in one registry: each law's torque, the built-in kernels' id
for it, LIGGGHTS' name for it, its revision and the engines that run it."""

from __future__ import annotations

from dataclasses import dataclass

from demcal.engine import layout
from demcal.errors import ConfigError

ENGINES = ("builtin", "liggghts")


@dataclass(frozen=True)
class RollingLaw:
    """A rolling-resistance law.

    Attributes
    ----------
    name : demcal's name, as configs and exports spell it.
    kernel : the built-in engine's switch (``demcal.engine.layout``), None if it lacks it.
    liggghts : LIGGGHTS' ``rolling_friction`` model, None if LIGGGHTS lacks it.
    export_liggghts : the model an export for LIGGGHTS writes (the nearest one for a law
        LIGGGHTS lacks).
    revision : raised when the built-in engine's law computes something new: a revision
        above 1 enters a run's digest, so a run store re-runs what the old law computed.
    summary : its torque, and where it comes from.
    """

    name: str
    kernel: int | None
    liggghts: str | None
    export_liggghts: str
    revision: int
    summary: str

    @property
    def engines(self) -> tuple[str, ...]:
        return tuple(e for e, ok in zip(ENGINES, (self.kernel is not None,
                                                  self.liggghts is not None), strict=True) if ok)


ROLLING_LAWS = {law.name: law for law in (
    RollingLaw("standard", layout.ROLL_STANDARD, None, "cdt", 1,
               "EDEM's: tau_i = -mu_r |F_n| R_i w_i/|w_i|, each particle's own spin and "
               "contact radius; torsion not removed"),
    # revision 2: the torque normalised by the full relative spin, as LIGGGHTS does (it was
    # its tangential part)
    RollingLaw("cdt_relative", layout.ROLL_CDT, "cdt", "cdt", 2,
               "LIGGGHTS' cdt: tau = -mu_r (k_n delta) R* w_r/|w_r|, w_r = w_i - w_j, then "
               "its normal (torsion) part removed"),
    RollingLaw("epsd", layout.ROLL_EPSD, "epsd", "epsd", 1,
               "Ai et al. (2011) elastic-plastic spring-dashpot, as LIGGGHTS' epsd: M += k_r "
               "w_r dt, k_r = 2.25 k_n mu_r^2 R*^2, |M| <= mu_r R* |F_n|, a dashpot "
               "eta_r 2 sqrt(I_r k_r) below the cap"),
    RollingLaw("epsd2", None, "epsd2", "epsd2", 1,
               "LIGGGHTS' epsd2 (Ai et al.'s spring without the dashpot); LIGGGHTS only"),
)}

# Each engine's default law: the paper's (EDEM's standard) on the built-in engine; LIGGGHTS
# lacks it, and epsd is the one whose static piles hold still.
DEFAULT_ROLLING = {"builtin": "standard", "liggghts": "epsd"}


def laws_for(engine: str) -> tuple[str, ...]:
    """The laws ``engine`` runs, its default first."""
    others = [n for n, law in ROLLING_LAWS.items()
              if engine in law.engines and n != DEFAULT_ROLLING[engine]]
    return (DEFAULT_ROLLING[engine], *others)


def rolling_law(name: str, engine: str = "builtin") -> RollingLaw:
    """The law ``name`` if ``engine`` runs it, else a ``ConfigError`` naming those it runs."""
    law = ROLLING_LAWS.get(name)
    if law is None or engine not in law.engines:
        what = "unknown rolling model; " if law is None else ""
        raise ConfigError(f"rolling_model = {name!r}: {what}engine = {engine!r} runs "
                          f"{', '.join(laws_for(engine))}")
    return law
