"""What a protocol watches, said once for either engine: quantities of the particles and
conditions on them.

A ``Quantity`` is a number of the system now: ``value(sim)`` on the built-in engine, and a
LIGGGHTS formula (``formula(deck)``) on the deck. Quantities add, subtract and scale by
numbers; comparing two gives a ``Condition`` (``>``, ``>=``, ``<``, ``<=``), and conditions
combine with ``&``. ``Simulation.run_until`` and ``Deck.run_until`` take them, so a test
states its protocol once:

>>> from demcal.engine.triggers import Elapsed, PileTop
>>> cleared = 0.01 * Elapsed() > PileTop() + 0.005  # a wall lifted at 0.01 m/s clears it
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from demcal.errors import ConfigError


def _num(x: float) -> str:
    return repr(float(x))


class Quantity:
    """A number of the system, evaluated at the end of a chunk of steps."""

    def value(self, sim, start: dict[Any, Any]) -> float:
        """Its value on ``sim`` (a ``Simulation``); ``start`` holds what ``AtStart`` froze."""
        raise NotImplementedError

    def formula(self, deck, label: str) -> str:
        """A LIGGGHTS equal-style formula of it (the deck may define computes for it)."""
        raise NotImplementedError

    def frozen(self) -> list[AtStart]:
        """The ``AtStart`` quantities inside it."""
        return []

    def __add__(self, other) -> Quantity:
        return Sum(self, _quantity(other), 1.0)

    def __radd__(self, other) -> Quantity:
        return Sum(_quantity(other), self, 1.0)

    def __sub__(self, other) -> Quantity:
        return Sum(self, _quantity(other), -1.0)

    def __mul__(self, k: float) -> Quantity:
        return Scaled(self, float(k))

    __rmul__ = __mul__

    def __gt__(self, other) -> Condition:
        return Compare(self, _quantity(other), ">")

    def __ge__(self, other) -> Condition:
        return Compare(self, _quantity(other), ">=")

    def __lt__(self, other) -> Condition:
        return Compare(self, _quantity(other), "<")

    def __le__(self, other) -> Condition:
        return Compare(self, _quantity(other), "<=")


def _quantity(x) -> Quantity:
    if isinstance(x, Quantity):
        return x
    if isinstance(x, int | float | np.floating | np.integer) and np.isfinite(x):
        return Constant(float(x))
    raise ConfigError(f"{x!r}: a condition compares quantities or finite numbers")


@dataclass(frozen=True, eq=False)
class Constant(Quantity):
    number: float

    def value(self, sim, start):
        return self.number

    def formula(self, deck, label):
        return _num(self.number)


@dataclass(frozen=True, eq=False)
class Sum(Quantity):
    a: Quantity
    b: Quantity
    sign: float

    def value(self, sim, start):
        return self.a.value(sim, start) + self.sign * self.b.value(sim, start)

    def formula(self, deck, label):
        op = "+" if self.sign > 0 else "-"
        return f"({self.a.formula(deck, label)}{op}{self.b.formula(deck, label)})"

    def frozen(self):
        return self.a.frozen() + self.b.frozen()


@dataclass(frozen=True, eq=False)
class Scaled(Quantity):
    q: Quantity
    k: float

    def value(self, sim, start):
        return self.k * self.q.value(sim, start)

    def formula(self, deck, label):
        return f"({_num(self.k)}*{self.q.formula(deck, label)})"

    def frozen(self):
        return self.q.frozen()


@dataclass(frozen=True, eq=False)
class AtStart(Quantity):
    """``q``'s value when the ``run_until`` watching it began (a reference level); the
    engine keeps it under this object (``start[self]``, a deck variable)."""

    q: Quantity

    def value(self, sim, start):
        return start[self]

    def formula(self, deck, label):
        return deck.frozen_variable(label, self)

    def frozen(self):
        return [self]


class Elapsed(Quantity):
    """Time [s] since the ``run_until`` watching it began."""

    def value(self, sim, start):
        return (sim.step - start["step"]) * sim.dt

    def formula(self, deck, label):
        return f"((step-v_{label}_start)*dt)"


@dataclass(frozen=True, eq=False)
class Particle(Quantity):
    """Particle ``index``'s ``x``, ``y``, ``z`` [m] or ``vx``, ``vy``, ``vz`` [m/s]."""

    index: int
    what: str

    def __post_init__(self):
        if self.what not in ("x", "y", "z", "vx", "vy", "vz"):
            raise ConfigError(f"Particle what = {self.what!r}: one of x y z vx vy vz")

    def value(self, sim, start):
        arr = sim.state.velocity if self.what.startswith("v") else sim.state.position
        return float(arr[self.index, "xyz".index(self.what[-1])])

    def formula(self, deck, label):
        return f"{self.what}[{self.index + 1}]"


@dataclass(frozen=True, eq=False)
class CentreOfMass(Quantity):
    """The particles' centre of mass along ``axis`` (``x``, ``y``, ``z`` [m]) or its velocity
    (``vx``, ``vy``, ``vz`` [m/s]) (the body's own centre for one body)."""

    axis: str

    def __post_init__(self):
        if self.axis not in ("x", "y", "z", "vx", "vy", "vz"):
            raise ConfigError(f"CentreOfMass axis = {self.axis!r}: one of x y z vx vy vz")

    def value(self, sim, start):
        k = "xyz".index(self.axis[-1])
        s = sim.state
        c = s.clumps
        sphere = s.velocity if self.axis.startswith("v") else s.position
        clump = c.velocity if self.axis.startswith("v") else c.position
        free = s.free & ~s.removed
        if c.n == 1 and not free.any():
            return float(clump[0, k])
        alive = s.alive()
        mass = np.concatenate([s.mass[free], c.mass[alive]])
        pos = np.concatenate([sphere[free, k], clump[alive, k]])
        return float((mass * pos).sum() / mass.sum())

    def formula(self, deck, label):
        kind = "vcm" if self.axis.startswith("v") else "xcm"
        return f"{kind}(all,{self.axis[-1]})"


class Lowest(Quantity):
    """The lowest sphere bottom, min(z - r) [m], of the particles left."""

    def value(self, sim, start):
        s = sim.state
        keep = ~s.removed
        return float((s.position[keep, 2] - s.radius[keep]).min())

    def formula(self, deck, label):
        return deck.compute("bottom", f"variable bottom atom z-{deck.radius_formula()}",
                            "compute bottom all reduce min v_bottom")


class PileTop(Quantity):
    """The highest sphere top, max(z + r) [m], of the particles left."""

    def value(self, sim, start):
        s = sim.state
        keep = ~s.removed
        return float((s.position[keep, 2] + s.radius[keep]).max())

    def formula(self, deck, label):
        return deck.compute("top", f"variable top atom z+{deck.radius_formula()}",
                            "compute top all reduce max v_top")


@dataclass(frozen=True, eq=False)
class MassAbove(Quantity):
    """The mass [kg] of the particles left whose centres lie above the height ``z`` [m] (a
    clump by its centre on the built-in engine, by its members' shares on LIGGGHTS): what
    a silo still holds above its orifice plane."""

    z: float

    def value(self, sim, start):
        s = sim.state
        free = s.free & (s.position[:, 2] > self.z)  # free: neither a member nor removed
        c = s.clumps
        clumps = s.alive() & (c.position[:, 2] > self.z)
        return float(s.mass[free].sum() + c.mass[clumps].sum())

    def formula(self, deck, label):
        name = "above_" + f"{self.z:.6e}".replace("-", "m").replace(".", "p").replace("+", "")
        return deck.variable(name, f"region {name} block INF INF INF INF {_num(self.z)} INF "
                             "units box", f"variable {name} equal mass(all,{name})")


class MovingEnergy(Quantity):
    """Kinetic energy per particle left [J] (a free sphere or a clump), of translation and of
    rotation about horizontal axes (``ParticleState.moving_energy``): what moves a pile,
    a free sphere's spin about z left out."""

    def value(self, sim, start):
        st = sim.state
        left = int(st.free.sum()) + int(st.alive().sum())
        return st.moving_energy() / max(left, 1)

    def formula(self, deck, label):
        return deck.moving_energy()


class Condition:
    """A boolean of quantities, checked at the end of each chunk of a ``run_until``."""

    def holds(self, sim, start: dict[Any, Any]) -> bool:
        raise NotImplementedError

    def formula(self, deck, label: str) -> str:
        raise NotImplementedError

    def frozen(self) -> list[AtStart]:
        raise NotImplementedError

    def __and__(self, other: Condition) -> Condition:
        return All(self, other)


@dataclass(frozen=True, eq=False)
class Compare(Condition):
    a: Quantity
    b: Quantity
    op: str

    def holds(self, sim, start):
        a, b = self.a.value(sim, start), self.b.value(sim, start)
        return bool({">": a > b, ">=": a >= b, "<": a < b, "<=": a <= b}[self.op])

    def formula(self, deck, label):
        return f"$({self.a.formula(deck, label)}) {self.op} $({self.b.formula(deck, label)})"

    def frozen(self):
        return self.a.frozen() + self.b.frozen()


@dataclass(frozen=True, eq=False)
class All(Condition):
    a: Condition
    b: Condition

    def holds(self, sim, start):
        return self.a.holds(sim, start) and self.b.holds(sim, start)

    def formula(self, deck, label):
        return f"({self.a.formula(deck, label)}) && ({self.b.formula(deck, label)})"

    def frozen(self):
        return self.a.frozen() + self.b.frozen()


@dataclass
class Outcome:
    """What a protocol left, on either engine: the particles left in the domain (positions
    [m], radii [m], velocities [m/s]), each ``run_until``'s step when its condition held
    (``None``: it hit its cap), the last value each ``settle`` watched (``energy[label]``
    [J per particle]), the recorded ``series`` (rows of step and quantities), the step
    count and time step, and the label of the required ``run_until`` that failed and
    stopped the protocol (``halted``)."""

    position: np.ndarray
    radius: np.ndarray
    velocity: np.ndarray
    events: dict[str, int | None]
    energy: dict[str, float]
    series: dict[str, np.ndarray]
    step: int
    dt: float
    halted: str | None = None

    @property
    def time(self) -> float:
        return self.step * self.dt

    def reached(self, label: str) -> bool:
        return self.events.get(label) is not None
