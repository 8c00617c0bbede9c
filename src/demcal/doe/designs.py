"""Designs of experiments in coded and actual units.

A ``Factor`` maps coded -1 / +1 to its actual low / high (centre and half-range between);
a ``Design`` is a coded run matrix with its factors, optional blocks and a run order.
Run rows are kept in standard order (Design-Expert's: the first factor changes fastest in
factorial parts, then axial points, then centre points); ``randomized(seed)`` shuffles the
run order only. Where pyDOE3 gives a design exactly it is used (two-level factorials,
fractional factorials, Box-Behnken, Plackett-Burman); the central composite design is built
here because pyDOE3 splits its centre points between the factorial and axial blocks and
orders its points differently from Design-Expert; the Latin hypercube comes from
``scipy.stats.qmc`` (seeded). Both are imported where a design needs them: reading this module
(the CLI does, for ``DESIGNS``) costs no scipy.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from demcal.errors import ConfigError
from demcal.io.tables import read_csv_columns


@dataclass(frozen=True)
class Factor:
    """A factor with its actual values at coded -1 (``low``) and +1 (``high``)."""

    name: str
    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.high > self.low):
            raise ConfigError(f"factor {self.name!r}: low = {self.low}, high = {self.high}: "
                              "need finite values with high > low")

    @property
    def center(self) -> float:
        return 0.5 * (self.low + self.high)

    @property
    def half_range(self) -> float:
        return 0.5 * (self.high - self.low)

    def code(self, actual):
        return (np.asarray(actual, dtype=float) - self.center) / self.half_range

    def decode(self, coded):
        return self.center + np.asarray(coded, dtype=float) * self.half_range

    @classmethod
    def parse(cls, spec: str) -> Factor:
        """A factor from ``NAME=LOW:HIGH`` (the actual values at coded -1 and +1)."""
        name, eq, rng = spec.partition("=")
        low, colon, high = rng.partition(":")
        if not (eq and colon):
            raise ConfigError(f"--factor {spec!r}: expected NAME=LOW:HIGH (numbers; the "
                              "actual values at coded -1 and +1)")
        try:
            lo, hi = float(low), float(high)
        except ValueError:
            raise ConfigError(f"--factor {spec!r}: expected NAME=LOW:HIGH with LOW and HIGH "
                              "numbers") from None
        name = name.strip()
        if not name:
            raise ConfigError(f"--factor {spec!r}: the factor needs a name before '='")
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ConfigError(f"--factor {spec!r}: LOW and HIGH must be finite numbers")
        if not hi > lo:
            raise ConfigError(f"--factor {spec!r}: high {hi:g} must exceed low {lo:g}")
        return cls(name, lo, hi)


def parse_factors(specs: list[str]) -> list[Factor]:
    """``NAME=LOW:HIGH`` specs as factors; each malformed one named with its reason."""
    out: list[Factor] = []
    for spec in specs:
        f = Factor.parse(spec)
        if f.name in (g.name for g in out):
            raise ConfigError(f"--factor {spec!r}: factor {f.name!r} is given twice")
        out.append(f)
    return out


def factors_of_columns(columns: dict[str, np.ndarray], exclude: set) -> list[Factor]:
    """A factor per column not in ``exclude`` (and not a ``*_coded`` one), coded -1 and +1
    at the column's extremes: how a table of runs in actual units is read by default."""
    return [Factor(c, float(v.min()), float(v.max())) for c, v in columns.items()
            if c not in exclude and not c.endswith("_coded")]


@dataclass(frozen=True)
class Design:
    """Coded runs (n, k) of ``factors``; ``blocks`` (n,) labels (numbers or text) or None;
    ``order`` the run order (a permutation of the rows; identity = standard order)."""

    kind: str
    factors: tuple[Factor, ...]
    coded: np.ndarray
    blocks: np.ndarray | None = None
    order: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        coded = np.asarray(self.coded, dtype=float)
        if coded.ndim != 2 or coded.shape[1] != len(self.factors):
            raise ConfigError(f"design: {coded.shape} runs for {len(self.factors)} factors")
        object.__setattr__(self, "coded", coded)
        if self.blocks is not None:
            blocks = np.asarray(self.blocks)
            if blocks.shape != (coded.shape[0],):
                raise ConfigError(f"design: {blocks.size} block labels for {coded.shape[0]} "
                                  "runs")
            object.__setattr__(self, "blocks", blocks)
        if self.order is None:
            object.__setattr__(self, "order", np.arange(coded.shape[0]))

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.factors]

    @property
    def runs(self) -> int:
        return self.coded.shape[0]

    @property
    def actual(self) -> np.ndarray:
        """The runs in actual units, standard order."""
        return np.column_stack([f.decode(self.coded[:, j]) for j, f in enumerate(self.factors)])

    def randomized(self, seed: int) -> Design:
        """The same runs in a random run order (seeded)."""
        return replace(self, order=np.random.default_rng(seed).permutation(self.runs))

    def to_csv(self, path: str | Path) -> None:
        """Rows in run order: std, run, [block,] factors in actual units, coded columns."""
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            head = ["std", "run", *(["block"] if self.blocks is not None else []), *self.names,
                    *(f"{n}_coded" for n in self.names)]
            w.writerow(head)
            actual = self.actual
            for run, std in enumerate(self.order, start=1):
                block = [self.blocks[std]] if self.blocks is not None else []
                w.writerow([std + 1, run, *block, *(f"{v:.10g}" for v in actual[std]),
                            *(f"{v:.10g}" for v in self.coded[std])])

    @classmethod
    def from_csv(cls, path: str | Path, factors: list[Factor] | None = None,
                 kind: str = "imported") -> Design:
        """Read a design written by ``to_csv`` (or any CSV with a column per factor in
        actual units). ``factors`` give the -1/+1 levels; by default each factor's range
        midpoint is its centre and the coded columns, if present, give the half-range."""
        cols = read_csv_columns(path, text={"block"})
        names = [f.name for f in factors] if factors else [
            c for c in cols if c not in ("std", "run", "block") and not c.endswith("_coded")]
        missing = [n for n in names if n not in cols]
        if missing:
            raise ConfigError(f"{path}: no column {', '.join(missing)} (columns: "
                              f"{', '.join(cols)})")
        actual = np.column_stack([cols[n] for n in names])
        if factors is None:
            factors = []
            for j, n in enumerate(names):
                lo, hi = actual[:, j].min(), actual[:, j].max()
                c = cols.get(f"{n}_coded")
                if c is not None and np.any(np.isclose(c, -1)) and np.any(np.isclose(c, 1)):
                    lo = float(actual[np.isclose(c, -1), j].mean())  # the -1 / +1 rows
                    hi = float(actual[np.isclose(c, 1), j].mean())
                elif c is not None and np.ptp(c) > 0:
                    half = np.ptp(actual[:, j]) / np.ptp(c)
                    mid = int(np.argmin(np.abs(c)))
                    center = actual[mid, j] - c[mid] * half
                    lo, hi = center - half, center + half
                factors.append(Factor(n, float(lo), float(hi)))
        coded = np.column_stack([f.code(actual[:, j]) for j, f in enumerate(factors)])
        blocks = cols.get("block")
        order = None
        if "std" in cols:  # file rows are in run order; std numbers the standard order
            std = np.asarray(cols["std"], dtype=int) - 1
            if sorted(std) != list(range(len(std))):
                raise ConfigError(f"{path}: column std must number the runs 1..{len(std)}")
            coded[std] = coded.copy()
            if blocks is not None:
                blocks[std] = blocks.copy()
            order = std
        return cls(kind, tuple(factors), coded, blocks, order)


# ---------------------------------------------------------------- generators


def _pydoe3():
    import pyDOE3

    return pyDOE3


MAX_RUNS = 100_000  # far beyond any design run as experiments; refused before it is built
MAX_CENTER = 1000


def _check_runs(what: str, runs: int, center: int = 0) -> None:
    """Refuse a design too large to run, or a centre count out of range, before building
    it: its run count named against the limit."""
    if not 0 <= center <= MAX_CENTER:
        raise ConfigError(f"{what}: center = {center}: must be from 0 to {MAX_CENTER}")
    if runs > MAX_RUNS:
        raise ConfigError(f"{what}: {runs:,} runs; at most {MAX_RUNS:,} runs")


def _factors(factors) -> tuple[Factor, ...]:
    out = tuple(f if isinstance(f, Factor) else Factor(*f) for f in factors)
    if not out:
        raise ConfigError("design: give at least one factor")
    names = [f.name for f in out]
    if len(set(names)) != len(names):
        raise ConfigError(f"design: factor names {names} must be distinct")
    return out


def sweep(name: str, start: float, stop: float, step: float) -> Design:
    """One factor from ``start`` to ``stop`` (inclusive) in ``step`` (paper Tables 1-3)."""
    if not step > 0 or not stop > start:
        raise ConfigError(f"sweep {name}: start {start}, stop {stop}, step {step}: need "
                          "stop > start and step > 0")
    count = round((stop - start) / step) + 1
    values = start + step * np.arange(count)
    if abs(values[-1] - stop) > 1e-9 * max(abs(stop), 1.0):
        raise ConfigError(f"sweep {name}: step {step} does not divide {start}..{stop}")
    f = Factor(name, start, stop)
    return Design("sweep", (f,), f.code(values)[:, None])


def steepest_ascent(factors, levels: int) -> Design:
    """All factors stepped together from their low to their high in ``levels`` levels
    (paper Table 4: 7 levels of B1 0.15-0.75, B2 0.20-0.50, B3 0.02-0.20)."""
    fs = _factors(factors)
    if not 2 <= levels <= MAX_RUNS:
        raise ConfigError(f"steepest ascent: levels = {levels}: need 2 to {MAX_RUNS:,}")
    t = np.linspace(-1.0, 1.0, levels)
    return Design("steepest_ascent", fs, np.repeat(t[:, None], len(fs), axis=1))


def rotatable_alpha(k: int) -> float:
    """The axial distance of a rotatable CCD: (2^k)^(1/4) (1.682 for k = 3)."""
    return (2.0 ** k) ** 0.25


def central_composite(factors, kind: str = "rotatable", center: int = 6,
                      alpha: float | None = None, blocks: bool = False) -> Design:
    """Central composite design in Design-Expert's standard order: 2^k factorial points
    (first factor fastest), 2k axial points (-a, +a per factor), ``center`` centre points.

    ``kind``: ``rotatable`` (circumscribed, a = (2^k)^(1/4); the paper's 20 runs for k = 3
    with 6 centre points), ``face`` (a = 1) or ``inscribed`` (the rotatable design scaled
    so its axial points sit at +-1). ``alpha`` overrides a. ``blocks``: two blocks, the
    factorial points with half the centre points, and the axial points with the rest.
    """
    fs = _factors(factors)
    k = len(fs)
    if k < 2:
        raise ConfigError(f"central composite: {k} factor(s): need >= 2")
    _check_runs("central composite", 2**k + 2 * k + center, center)
    kinds = {"rotatable": rotatable_alpha(k), "face": 1.0, "inscribed": rotatable_alpha(k)}
    if kind not in kinds:
        raise ConfigError(f"central composite kind {kind!r}: allowed {', '.join(kinds)}")
    a = kinds[kind] if alpha is None else float(alpha)
    if not (math.isfinite(a) and a > 0):
        raise ConfigError(f"central composite: alpha = {alpha}: must be > 0")
    cube = _pydoe3().ff2n(k)[:, ::-1]  # pyDOE3 changes the last factor fastest
    axial = np.zeros((2 * k, k))
    for j in range(k):
        axial[2 * j, j], axial[2 * j + 1, j] = -a, a
    centre = np.zeros((center, k))
    if kind == "inscribed":
        cube, axial = cube / a, axial / a
    coded = np.vstack([cube, axial, centre])
    block = None
    if blocks:
        first = center - center // 2
        block = np.concatenate([np.ones(len(cube) + first, int),
                                np.full(len(axial) + center // 2, 2)])
        coded = np.vstack([cube, centre[:first], axial, centre[first:]])
    return Design(f"ccd_{kind}", fs, coded, block)


def box_behnken(factors, center: int = 3) -> Design:
    """Box-Behnken design (pyDOE3), ``center`` centre points."""
    fs = _factors(factors)
    if len(fs) < 3:
        raise ConfigError(f"Box-Behnken: {len(fs)} factors: need >= 3")
    _check_runs("Box-Behnken", 2 * len(fs) * (len(fs) - 1) + center, center)
    return Design("box_behnken", fs, _pydoe3().bbdesign(len(fs), center=center))


def full_factorial(factors, center: int = 0) -> Design:
    """Two-level full factorial 2^k (first factor fastest), plus ``center`` centre points."""
    fs = _factors(factors)
    _check_runs(f"full factorial of {len(fs)} factors", 2 ** len(fs) + center, center)
    cube = _pydoe3().ff2n(len(fs))[:, ::-1]
    return Design("full_factorial", fs, np.vstack([cube, np.zeros((center, len(fs)))]))


def three_level_factorial(factors, center: int = 0) -> Design:
    """Full 3^k factorial at coded -1, 0, +1 (first factor fastest; pyDOE3), plus
    ``center`` centre points beyond the one it holds."""
    fs = _factors(factors)
    _check_runs(f"3-level factorial of {len(fs)} factors", 3 ** len(fs) + center, center)
    levels = _pydoe3().fullfact([3] * len(fs)) - 1.0
    return Design("three_level_factorial", fs,
                  np.vstack([levels, np.zeros((center, len(fs)))]))


def augment_axial(design: Design, alpha: float | None = None, center: int = 2) -> Design:
    """The second stage of a sequential response-surface study: a two-level factorial or
    fraction (its runs, centre points included, become one block) augmented with 2k axial
    points at +-``alpha`` and ``center`` centre points in a new block, a central composite
    design. A resolution-V fraction augmented so supports the full quadratic model.
    ``alpha`` defaults to the rotatable (n_cube)^(1/4), n_cube the cube's runs."""
    x = design.coded
    cube = np.any(x != 0, axis=1)
    if not np.all(np.isin(x[cube], (-1.0, 1.0))) or not cube.any():
        raise ConfigError(f"augment {design.kind}: needs a two-level design (every "
                          "non-centre run at coded -1/+1)")
    k = len(design.factors)
    _check_runs("augment", len(x) + 2 * k + center, center)
    a = float(cube.sum()) ** 0.25 if alpha is None else float(alpha)
    if not (math.isfinite(a) and a > 0):
        raise ConfigError(f"augment: alpha = {alpha}: must be > 0")
    axial = np.zeros((2 * k, k))
    for j in range(k):
        axial[2 * j, j], axial[2 * j + 1, j] = -a, a
    old = np.ones(len(x), int) if design.blocks is None else np.asarray(design.blocks)
    if np.issubdtype(old.dtype, np.integer):  # numbered blocks: the next number
        block = np.concatenate([old, np.full(2 * k + center, old.max() + 1)])
    else:
        block = np.concatenate([old.astype(str), np.full(2 * k + center, "axial")])
    return Design(f"{design.kind}+axial", design.factors,
                  np.vstack([x, axial, np.zeros((center, k))]), block)


def fractional_factorial(factors, generator: str) -> Design:
    """Two-level fractional factorial from a generator string, e.g. "a b c ab" (pyDOE3)."""
    fs = _factors(factors)
    words = generator.split()
    if len(words) != len(fs):
        raise ConfigError(f"fractional factorial: generator {generator!r} has {len(words)} "
                          f"columns for {len(fs)} factors")
    cores = [w.lstrip("+-") for w in words]  # a sign flips a generated column
    mains = [w for w in cores if len(w) == 1]
    letters = "abcdefghijklmnopqrstuvwxyz"[:len(mains)]
    if mains != list(letters) or not all(set(w) <= set(letters) and len(set(w)) == len(w)
                                         for w in cores):
        raise ConfigError(f"fractional factorial: generator {generator!r}: the main factors "
                          f"are the letters {' '.join(letters) or 'a b c'} in order, and each "
                          "other column a product of distinct main letters, e.g. 'a b c ab'")
    _check_runs("fractional factorial", 2 ** len(mains))
    try:
        return Design("fractional_factorial", fs, _pydoe3().fracfact(generator))
    except ValueError as err:  # anything pyDOE3 still refuses, with its reason
        raise ConfigError(f"fractional factorial: generator {generator!r}: {err}") from None


def plackett_burman(factors) -> Design:
    """Plackett-Burman screening design (pyDOE3)."""
    fs = _factors(factors)
    return Design("plackett_burman", fs, _pydoe3().pbdesign(len(fs)))


def latin_hypercube(factors, samples: int, seed: int) -> Design:
    """Latin hypercube of ``samples`` runs over [-1, 1] per factor (scipy, seeded)."""
    fs = _factors(factors)
    if not 2 <= samples <= MAX_RUNS:
        raise ConfigError(f"Latin hypercube: samples = {samples}: need 2 to {MAX_RUNS:,}")
    from scipy.stats import qmc

    unit = qmc.LatinHypercube(d=len(fs), seed=seed).random(samples)
    return Design("latin_hypercube", fs, 2.0 * unit - 1.0)


# The designs by name, as the CLI and configs spell them.
DESIGNS = ("ccd", "face", "inscribed", "box-behnken", "factorial", "three-level",
           "fractional", "plackett-burman", "lhs", "ascent")


def make_design(kind: str, factors, center: int = 6, alpha: float | None = None,
                blocks: bool = False, generator: str = "", levels: int = 7,
                samples: int = 10, seed: int = 0, augment: bool = False) -> Design:
    """The design ``kind`` (one of ``DESIGNS``) of ``factors``: ``center`` centre points
    (ccd, box-behnken, factorial; with ``augment``, of the axial block), the CCD's
    ``alpha`` (None: rotatable) and ``blocks``, the fractional ``generator``, the ascent's
    ``levels``, the Latin hypercube's ``samples`` and ``seed``; ``augment``: a factorial or
    fractional design plus an axial block (``augment_axial``)."""
    makers = {
        "ccd": lambda: central_composite(factors, "rotatable", center, alpha, blocks),
        "face": lambda: central_composite(factors, "face", center, alpha, blocks),
        "inscribed": lambda: central_composite(factors, "inscribed", center, alpha, blocks),
        "box-behnken": lambda: box_behnken(factors, center),
        "factorial": lambda: full_factorial(factors, 0 if augment else center),
        "three-level": lambda: three_level_factorial(factors, center),
        "fractional": lambda: fractional_factorial(factors, generator),
        "plackett-burman": lambda: plackett_burman(factors),
        "lhs": lambda: latin_hypercube(factors, samples, seed),
        "ascent": lambda: steepest_ascent(factors, levels),
    }
    if kind not in makers:
        raise ConfigError(f"design {kind!r}: allowed {', '.join(DESIGNS)}")
    if augment and kind not in ("factorial", "fractional"):
        raise ConfigError(f"--augment: applies to factorial and fractional designs, not "
                          f"{kind!r}")
    design = makers[kind]()
    return augment_axial(design, alpha, center) if augment else design
