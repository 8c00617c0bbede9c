"""Deck: one LIGGGHTS run written from the objects demcal's own engine takes.

``Deck(model, state, walls, gravity, dt, bounds)`` mirrors ``engine.Simulation``: the contact
model becomes ``fix property/global`` tables over atom types (type k + 1 = the model's
material k), the particles a data file (free spheres integrated by ``nve/sphere``; each clump
a molecule of a ``fix rigid molecule`` body whose mass, centre and inertia tensor demcal
writes (``infile``: overlapping members would count their overlaps twice), its members'
pairs excluded from the neighbour lists), walls ``wall/gran`` primitives (planes on a
coordinate axis) or ``mesh/surface`` STL files (plates, cylinders, meshes), gravity a
``fix gravity`` whose direction may be a formula of the time ``v_t``. The protocol is
written in the verbs ``Simulation`` offers (``run``, ``run_until`` and ``settle`` on a
``triggers.Condition``, ``set_wall_velocity``, ``record``); ``finish`` writes the folder,
runs LIGGGHTS and returns the same ``triggers.Outcome`` the built-in engine does
(``execute`` gives the raw ``DeckRun``: screen output, dumps, prints).

Where LIGGGHTS' physics differs from demcal's, and what it refuses, is in docs/physics.md;
``check_model`` refuses it here first, with the field and the limit.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from demcal.contact.hertz_mindlin import HertzMindlin
from demcal.contact.rolling import rolling_law
from demcal.engine.clumps import rotation_matrix
from demcal.engine.simulation import time_step
from demcal.engine.state import ParticleState
from demcal.engine.triggers import Condition, Outcome, Quantity
from demcal.errors import ConfigError
from demcal.geometry.walls import Cylinder, Mesh, Plane, Plate, Wall
from demcal.liggghts import binary
from demcal.liggghts.dump import read_dump

MIN_YOUNG = 5e6  # Pa: LIGGGHTS refuses softer materials
MIN_RESTITUTION = 0.05  # LIGGGHTS refuses restitution <= 0.05
DUMP_COLUMNS = "id type radius x y z vx vy vz omegax omegay omegaz"
PRINT = "DEMCAL"  # prefix of the values a protocol prints for Python to read back
END = "demcal_end"  # the script's last label: a required run_until that failed jumps there


def check_model(model: HertzMindlin) -> str:
    """LIGGGHTS' name of the model's rolling law; ``ConfigError`` for what LIGGGHTS cannot
    run (a rolling law it lacks, E < 5 MPa, e <= 0.05)."""
    law = rolling_law(model.rolling, "liggghts")
    for m in model.materials:
        if m.youngs_modulus < MIN_YOUNG:
            raise ConfigError(f"material {m.name}: youngs_modulus = {m.youngs_modulus:.4g} Pa: "
                              f"LIGGGHTS needs >= {MIN_YOUNG:.0e} Pa")
    for inter in model.interactions:
        if not MIN_RESTITUTION < inter.restitution <= 1.0:
            raise ConfigError(f"restitution of {'-'.join(inter.materials)} = "
                              f"{inter.restitution:.4g}: LIGGGHTS needs 0.05 < e <= 1")
    return law.liggghts


def num(v: float) -> str:
    """Shortest text that reads back as the same float."""
    return repr(float(v))


def material_lines(model: HertzMindlin) -> list[str]:
    """``fix property/global`` of every material and pair (full matrices: a wall-wall pair,
    which never touches, gets the first interaction of the wall's material)."""
    mats, n = model.materials, len(model.materials)
    by_pair = {frozenset(i.materials): i for i in model.interactions}

    def pair(a, b):
        if frozenset((a.name, b.name)) in by_pair:
            return by_pair[frozenset((a.name, b.name))]
        return next(i for i in model.interactions if a.name in i.materials or
                    b.name in i.materials)

    def matrix(attr):
        return " ".join(num(getattr(pair(a, b), attr)) for a in mats for b in mats)

    lines = [
        "fix m1 all property/global youngsModulus peratomtype "
        + " ".join(num(m.youngs_modulus) for m in mats),
        "fix m2 all property/global poissonsRatio peratomtype "
        + " ".join(num(m.poisson_ratio) for m in mats),
        f"fix m3 all property/global coefficientRestitution peratomtypepair {n} "
        + matrix("restitution"),
        f"fix m4 all property/global coefficientFriction peratomtypepair {n} "
        + matrix("static_friction"),
        f"fix m5 all property/global coefficientRollingFriction peratomtypepair {n} "
        + matrix("rolling_friction"),
    ]
    if model.rolling == "epsd":  # Ai et al.'s rolling dashpot, demcal's eta_r
        lines.append(f"fix m6 all property/global coefficientRollingViscousDamping "
                     f"peratomtypepair {n} " + " ".join([num(model.rolling_damping)] * n * n))
    return lines


def contact_model(model: HertzMindlin) -> str:
    return f"model hertz tangential history rolling_friction {check_model(model)}"


def wall_mesh(wall: Wall) -> Mesh:
    """A plate, cylinder or mesh as triangles (LIGGGHTS' mesh/surface)."""
    if isinstance(wall, Mesh):
        return wall
    if isinstance(wall, Plate):
        n, u = np.asarray(wall.normal), np.asarray(wall.axis)
        v = np.cross(n, u)
        a, b = 0.5 * wall.size[0] * u, 0.5 * wall.size[1] * v
        c = np.asarray(wall.center)
        corners = np.array([c - a - b, c + a - b, c + a + b, c - a + b])
        return Mesh(corners, np.array([[0, 1, 2], [0, 2, 3]]), wall.material)
    if isinstance(wall, Cylinder):
        axis = np.asarray(wall.axis)
        if not np.allclose(np.abs(axis), (0.0, 0.0, 1.0)):
            raise ConfigError(f"Cylinder axis = {wall.axis}: the LIGGGHTS deck writes "
                              "vertical cylinders only")
        base = np.asarray(wall.base) - (wall.height * axis if axis[2] < 0 else 0.0)
        return _cylinder_mesh(base, wall.radius, wall.height, wall.material)
    raise ConfigError(f"wall {type(wall).__name__}: no LIGGGHTS counterpart")


def _cylinder_mesh(base, radius: float, height: float, material: str,
                   segments: int = 48) -> Mesh:
    """A vertical cylinder as ``segments`` facets around (their middles lie 0.2 % of the
    radius inside the true cylinder) in rings at most 40 facet widths high: LIGGGHTS refuses
    needle-like triangles (its mesh curvature check), and every triangle costs time."""
    chord = 2 * radius * np.sin(np.pi / segments)
    rings = max(int(np.ceil(height / (40 * chord))), 1)
    a = 2 * np.pi * np.arange(segments) / segments
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a), np.zeros(segments)])
    z = np.linspace(0.0, height, rings + 1)
    lift = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    vertices = np.concatenate([ring + up for up in lift]) + np.asarray(base, float)
    k = np.arange(segments)
    nxt = (k + 1) % segments
    faces = np.concatenate([np.concatenate([np.column_stack([k, nxt, k + segments]),
                                            np.column_stack([nxt, nxt + segments,
                                                             k + segments])]) + r * segments
                            for r in range(rings)])
    return Mesh(vertices, faces, material)


def _axis_plane(wall: Plane) -> tuple[str, float] | None:
    """('z', offset) for a plane whose normal is ±z (LIGGGHTS' primitive planes, touched
    from either side: the same as demcal's half-space while the particles stay on its
    side), else None."""
    n = np.asarray(wall.normal, dtype=float)
    for k, axis in enumerate("xyz"):
        if np.allclose(np.abs(n), np.eye(3)[k]):
            return axis, float(wall.point[k])
    return None


@dataclass
class DeckRun:
    """What one LIGGGHTS run left: its screen output, the folder, ``printed`` values
    (``print "DEMCAL key value"`` lines, last one of each key wins), ``series`` (rows of
    ``print "DEMCAL> name v1 v2 ..."`` lines), the dumps' frames, the step count."""

    output: str
    folder: Path
    printed: dict[str, float]
    series: dict[str, np.ndarray]
    dumps: dict[str, list[dict[str, np.ndarray]]]
    step: int
    dt: float

    @property
    def time(self) -> float:
        return self.step * self.dt

    def final(self, name: str = "final") -> dict[str, np.ndarray]:
        frames = self.dumps.get(name)
        if not frames:
            raise binary.LiggghtsError(f"LIGGGHTS wrote no frame to {name}.dump in "
                                       f"{self.folder}")
        return frames[-1]


@dataclass
class Deck:
    """A LIGGGHTS run of the set-up demcal's engine takes (module docstring)."""

    model: HertzMindlin
    state: ParticleState
    walls: list[Wall]
    gravity: tuple
    dt: float | None = None
    bounds: tuple | None = None  # LIGGGHTS' box: spheres leaving it are dropped (as the
    # built-in engine removes them); default: around the particles and walls
    skin: float = 0.5  # neighbour skin as a fraction of the largest radius, as demcal's
    lines: list[str] = field(default_factory=list)
    files: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.contact = contact_model(self.model)
        self.dt = time_step(self.model, self.state, self.dt)[0]
        self._mesh_of: dict[int, str] = {}
        self._moving: set[int] = set()  # walls with a move/mesh fix now
        self._energy = False  # the settle energy's computes are defined
        self._computes: set[str] = set()
        self._variables: set[str] = set()  # equal-style variables defined (``variable``)
        self._required: set[str] = set()
        self._frozen: dict[tuple, str] = {}  # (label, AtStart) -> its variable
        self._thermo = ["step", "atoms"]
        self._header()

    # ------------------------------------------------------------------ set-up

    def _domain(self) -> np.ndarray:
        if self.bounds is not None:  # LIGGGHTS drops atoms leaving the box (lost ignore)
            return np.array(self.bounds, dtype=float).reshape(2, 3)
        pts = [self.state.position - self.state.radius[:, None],
               self.state.position + self.state.radius[:, None]]
        for w in self.walls:
            if not isinstance(w, Plane):
                pts.append(wall_mesh(w).vertices)
        allpts = np.vstack(pts)
        span = max(float(np.ptp(allpts, axis=0).max()), 1e-3)
        return np.array([allpts.min(axis=0) - 0.1 * span, allpts.max(axis=0) + 0.1 * span])

    def _header(self) -> None:
        st, mats = self.state, self.model.materials
        lo, hi = self._domain()
        self.files["particles.data"] = self._data_file(lo, hi)
        r_max = float(st.radius.max())
        self.lines += [
            "# written by demcal (demcal.liggghts.deck); SI units",
            "atom_style hybrid granular molecular" if np.any(st.body >= 0)
            else "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
            "communicate single vel yes", "units si",
            "hard_particles yes  # E above 1 GPa (steel walls) is allowed",
            "read_data particles.data",
            f"neighbor {num(self.skin * r_max)} bin", "neigh_modify delay 0",
            f"pair_style gran {self.contact}", "pair_coeff * *", *material_lines(self.model),
            f"timestep {num(self.dt)}",
            "variable t equal step*dt",
            "thermo_modify lost ignore norm no", "thermo 100000",
        ]
        clumped = st.body >= 0
        if np.any(clumped):
            self.files["bodies.txt"] = self._bodies()
            self.lines += ["group clumped molecule > 0",
                           "neigh_modify exclude molecule clumped",
                           "fix bodies clumped rigid molecule infile bodies.txt",
                           "group free subtract all clumped"]
        else:
            self.lines.append("group free union all")
        if np.any(~clumped):
            self.lines.append("fix integrate free nve/sphere")
        self._gravity()
        self._walls()
        for k, m in enumerate(mats):
            self.lines.append(f"# atom type {k + 1} = {m.name} ({m.kind})")

    def _data_file(self, lo, hi) -> str:
        st = self.state
        density = self._atom_density()
        molecule = ""
        if np.any(st.body >= 0):
            molecule = [f" {b + 1 if b >= 0 else 0}" for b in st.body]
        lines = ["LIGGGHTS data file written by demcal", "", f"{st.n} atoms",
                 f"{len(self.model.materials)} atom types", "",
                 f"{num(lo[0])} {num(hi[0])} xlo xhi", f"{num(lo[1])} {num(hi[1])} ylo yhi",
                 f"{num(lo[2])} {num(hi[2])} zlo zhi", "", "Atoms", ""]
        if molecule:  # hybrid granular molecular: x y z, then diameter density, molecule
            lines += [f"{k + 1} {st.material_type[k] + 1} {num(x)} {num(y)} {num(z)} "
                      f"{num(2 * st.radius[k])} {num(density[k])}{molecule[k]}"
                      for k, (x, y, z) in enumerate(st.position)]
        else:
            lines += [f"{k + 1} {st.material_type[k] + 1} {num(2 * st.radius[k])} "
                      f"{num(density[k])} {num(x)} {num(y)} {num(z)}"
                      for k, (x, y, z) in enumerate(st.position)]
        if np.any(st.velocity) or np.any(st.angular_velocity):
            lines += ["", "Velocities", ""]
            lines += [f"{k + 1} " + " ".join(num(v) for v in (*st.velocity[k],
                                                              *st.angular_velocity[k]))
                      for k in range(st.n)]
        return "\n".join(lines) + "\n"

    def _bodies(self) -> str:
        """``fix rigid ... infile``: per clump (its molecule ID) mass, centre of mass and the
        inertia tensor about it in the box frame, R diag(I) R^T."""
        c = self.state.clumps
        lines = ["# demcal clumps: id mass xcm ycm zcm ixx iyy izz ixy ixz iyz", str(c.n)]
        for b in range(c.n):
            r = rotation_matrix(c.orientation[b])
            t = r @ np.diag(c.inertia[b]) @ r.T
            values = (c.mass[b], *c.position[b], t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2],
                      t[1, 2])
            lines.append(f"{b + 1} " + " ".join(num(v) for v in values))
        return "\n".join(lines) + "\n"

    def _gravity(self) -> None:
        g = self.gravity
        if hasattr(g, "liggghts"):  # a function of time that writes itself as formulas
            g = g.liggghts()
        if all(isinstance(c, int | float) for c in g):
            mag = math.sqrt(sum(c * c for c in g))
            if mag == 0.0:  # no gravity: no fix (its direction would be 0/0)
                return
            self.lines.append(f"fix gravity all gravity {num(mag)} vector "
                              + " ".join(num(c / mag) for c in g))
            return
        # a direction given as formulas of v_t, the magnitude constant
        if len(g) != 4:
            raise ConfigError("gravity: a 3-vector, or (magnitude, fx, fy, fz) with LIGGGHTS "
                              "formulas of v_t")
        mag, *parts = g
        names = []
        for axis, expr in zip("xyz", parts, strict=True):
            self.lines.append(f"variable g{axis} equal {expr}")
            names.append(f"v_g{axis}")
        self.lines.append(f"fix gravity all gravity {num(mag)} vector {' '.join(names)}")

    def _walls(self) -> None:
        meshes = []
        for k, wall in enumerate(self.walls):
            mtype = [m.name for m in self.model.materials].index(wall.material) + 1
            if callable(wall.velocity) or any(wall.velocity):
                raise ConfigError(f"walls[{k}]: a wall's velocity in the LIGGGHTS deck is set "
                                  "by move_wall (constant velocities)")
            plane = _axis_plane(wall) if isinstance(wall, Plane) else None
            if isinstance(wall, Plane) and plane is None:
                raise ConfigError(f"walls[{k}]: a Plane of normal {wall.normal}: the LIGGGHTS "
                                  "deck writes planes of normal ±x, ±y or ±z")
            if plane:
                self.lines.append(f"fix wall{k} all wall/gran {self.contact} primitive type "
                                  f"{mtype} {plane[0]}plane {num(plane[1])}")
                continue
            name = f"mesh{k}"
            self.files[f"{name}.stl"] = wall_mesh(wall)
            self.lines.append(f"fix {name} all mesh/surface file {name}.stl type {mtype}")
            self._mesh_of[k] = name
            meshes.append(name)
        if meshes:
            self.lines.append(f"fix meshes all wall/gran {self.contact} mesh n_meshes "
                              f"{len(meshes)} meshes {' '.join(meshes)}")

    # ------------------------------------------------------------------ protocol

    def run(self, steps: int) -> None:
        self.lines.append(f"run {int(steps)}")

    def move_wall(self, wall: int, velocity) -> None:
        """Move mesh wall ``wall`` at a constant ``velocity`` from now on; (0, 0, 0) stops."""
        if wall not in self._mesh_of:
            raise ConfigError(f"wall = {wall}: only mesh walls (plates, cylinders, meshes) "
                              "move in the LIGGGHTS deck")
        if wall in self._moving:
            self.lines.append(f"unfix move{wall}")
            self._moving.discard(wall)
        if any(velocity):
            self.lines.append(f"fix move{wall} all move/mesh mesh {self._mesh_of[wall]} "
                              "linear " + " ".join(num(v) for v in velocity))
            self._moving.add(wall)

    def dump(self, name: str, every: int, group: str = "all") -> None:
        self.lines += [f"dump {name} {group} custom {int(every)} {name}.dump {DUMP_COLUMNS}",
                       f"dump_modify {name} sort id"]

    def undump(self, name: str) -> None:
        self.lines.append(f"undump {name}")

    def write_final(self, name: str = "final") -> None:
        self.lines.append(f"write_dump all custom {name}.dump {DUMP_COLUMNS} modify sort id")

    def print_value(self, key: str, expr: str) -> None:
        self.lines.append(f'print "{PRINT} {key} $({expr})"')

    def radius_formula(self) -> str:
        """An atom-style formula of each sphere's radius, from its mass and the (one)
        density the data file gives the spheres (LIGGGHTS 3.8 crashes on property/atom
        radius in a reduce); a clump's members carry its mass shared by volume, one density
        for every grain of a shape."""
        rho = np.unique(np.round(self._atom_density(), 9))
        if len(rho) != 1:
            raise ConfigError(f"particle densities {rho.tolist()}: the LIGGGHTS deck's energy "
                              "and height formulas need one density for every sphere")
        return f"(0.75*mass/(PI*{num(float(rho[0]))}))^(1/3)"

    def _atom_density(self) -> np.ndarray:
        """Each sphere's density as the data file writes it [kg/m^3]."""
        st = self.state
        volume = 4.0 / 3.0 * math.pi * st.radius**3
        clumped = st.body >= 0
        if not np.any(clumped):
            return st.mass / volume
        # members carry their clump's mass; LIGGGHTS wants each its own, and gravity pulls
        # on the members' masses: a clump's members share its mass by volume
        members = np.bincount(st.body[clumped], weights=volume[clumped], minlength=st.clumps.n)
        return np.where(clumped, st.mass / members[np.maximum(st.body, 0)], st.mass / volume)

    def row(self, name: str, *exprs: str) -> str:
        """The line that prints one row of series ``name`` (for ``run_until``'s
        ``lines_each``)."""
        return f'print "{PRINT}> {name} ' + " ".join(f"$({e})" for e in exprs) + '"'

    def thermo(self, *items: str) -> None:
        """Add thermo items: computes used in variables between runs must be current,
        which a thermo output at each run's last step makes them."""
        self._thermo += [i for i in items if i not in self._thermo]
        # thermo_style resets thermo_modify: lost atoms (left the box) must stay ignored
        self.lines += ["thermo_style custom " + " ".join(self._thermo),
                       "thermo_modify lost ignore norm no"]

    def run_until(self, condition: Condition | str, every: int, cap_steps: int, label: str,
                  required: bool = False, lines_each: tuple[str, ...] = (),
                  report: tuple[str, str] | None = None) -> None:
        """Run chunks of ``every`` steps until ``condition`` (a ``triggers.Condition``, or a
        LIGGGHTS boolean of ``$`` variables) holds or ``cap_steps`` pass; prints ``label`` 1
        if it held, 0 if not, ``label_step`` and the ``report`` (key, formula) then.
        ``required``: if it did not hold, the script skips to its end (``finish``)."""
        every = max(int(every), 1)
        if required:
            self._required.add(label)
        then = f"\"print '{PRINT} {label}_step $(step)'\""
        if report:
            then += f" \"print '{PRINT} {report[0]} $({report[1]})'\""
        lines = [f"variable {label}_start equal $(step)"]  # $(): a constant now
        if not isinstance(condition, str):
            for k, q in enumerate(condition.frozen()):
                self._frozen[(label, q)] = f"{label}_ref{k}"
                lines.append(f"variable {label}_ref{k} equal $({q.q.formula(self, label)})")
            condition = condition.formula(self, label)
        fail = f"jump SELF {END}" if required else f"jump SELF {label}_done"
        # the first chunk sets up (computes and fixes defined since the last run need it);
        # the others skip it: a set-up mid-contact would damp with the full-step velocity
        self.lines += [
            *lines,
            f"variable {label}_end equal $(step+{int(cap_steps)})",
            f"run {every} post no",
            f"label {label}_loop",
            *lines_each,
            f'if "{condition}" then "print \'{PRINT} {label} 1\'" {then} '
            f'"jump SELF {label}_done"',
            f'if "$(step) >= ${{{label}_end}}" then "print \'{PRINT} {label} 0\'" {then} '
            f'"{fail}"',
            f"run {every} pre no post no",
            f"jump SELF {label}_loop",
            f"label {label}_done",
        ]

    def frozen_variable(self, label: str, q) -> str:
        """The variable holding ``triggers.AtStart`` q's value at the start of ``label``."""
        return f"v_{self._frozen[(label, q)]}"

    def moving_energy(self) -> str:
        """The formula of the kinetic energy per particle left in the box, of translation and
        of rotation about horizontal axes (``ParticleState.moving_energy``)."""
        if not self._energy:
            self._energy = True
            # (count < 1) keeps an emptied box from dividing by zero (no max() in LIGGGHTS)
            self.lines += [
                f"compute {PRINT}ke all ke",
                f"variable {PRINT}tumble atom 0.2*mass*({self.radius_formula()})^2*"
                "(omegax^2+omegay^2)",
                f"compute {PRINT}tumble all reduce sum v_{PRINT}tumble",
                f"variable kepp equal (c_{PRINT}ke+c_{PRINT}tumble)/"
                f"({self._particles()}+(count(all)<1))"]
            self.thermo(f"c_{PRINT}ke", f"c_{PRINT}tumble", "v_kepp")
        return "v_kepp"

    def _particles(self) -> str:
        """The formula of the particles left: atoms, a clump counted once (by its members,
        as many in each clump as on average at the start)."""
        st = self.state
        if not np.any(st.body >= 0):
            return "count(all)"
        per = float(np.count_nonzero(st.body >= 0)) / st.clumps.n
        return f"(count(free)+count(clumped)/{num(per)})"

    def compute(self, name: str, *lines: str) -> str:
        """Define the compute ``name`` by ``lines`` once, kept current at every run's end
        (a thermo item); returns ``c_name``."""
        if name not in self._computes:
            self._computes.add(name)
            self.lines += list(lines)
            self.thermo(f"c_{name}")
        return f"c_{name}"

    def variable(self, name: str, *lines: str) -> str:
        """Define the equal-style variable ``name`` by ``lines`` once (a group function,
        current whenever it is read); returns ``v_name``."""
        if name not in self._variables:
            self._variables.add(name)
            self.lines += list(lines)
        return f"v_{name}"

    def settle(self, energy_per_particle: float, every: int, cap_steps: int, label: str,
               required: bool = False) -> None:
        """Run until the moving energy per particle (``moving_energy``) is below
        ``energy_per_particle`` [J]; prints it as ``label_energy``."""
        energy = self.moving_energy()
        self.run_until(f"${{kepp}} < {num(energy_per_particle)}", every, cap_steps, label,
                       required, report=(f"{label}_energy", energy))

    def set_wall_velocity(self, wall: int, velocity) -> None:
        """From now on move ``walls[wall]`` at ``velocity``, a constant vector [m/s]."""
        if callable(velocity):
            raise ConfigError(f"wall {wall}: the LIGGGHTS deck moves walls at constant "
                              "velocities, not functions of time")
        self.move_wall(wall, tuple(float(v) for v in velocity))

    def record(self, name: str, quantities: tuple[Quantity, ...], every: int = 1) -> None:
        """From now on, every ``every`` steps (and now), print a row (step, quantities...) of
        series ``name``; a quantity whose compute is defined here is not current before the
        next run, so then the rows start at the next step."""
        known = len(self._computes)
        row = " ".join(["$(step)", *(f"$({q.formula(self, name)})" for q in quantities)])
        now = [f'print "{PRINT}> {name} {row}"'] if len(self._computes) == known else []
        self.lines += [*now, f'fix {name} all print {int(every)} "{PRINT}> {name} {row}" '
                       "screen yes"]

    def stop_record(self, name: str) -> None:
        self.lines.append(f"unfix {name}")

    def finish(self, ranks: int = 1, folder: Path | None = None) -> Outcome:
        """Run the deck (``execute``) with the final state dumped, and read its ``Outcome``."""
        self.lines.append(f"label {END}")
        self.write_final()
        out = self.execute(ranks, folder)
        frame = out.final()
        events, energy = {}, {}
        for key, value in out.printed.items():
            if key.endswith("_step") and key[:-5] in out.printed:
                label = key[:-5]
                events[label] = int(value) if out.printed[label] == 1 else None
            elif key.endswith("_energy"):
                energy[key[:-7]] = value
        halted = next((k for k, v in events.items() if v is None and k in self._required),
                      None)
        return Outcome(np.column_stack([frame["x"], frame["y"], frame["z"]]),
                       np.asarray(frame["radius"]),
                       np.column_stack([frame["vx"], frame["vy"], frame["vz"]]), events,
                       energy, out.series, out.step, out.dt, halted)

    # ------------------------------------------------------------------ running

    def script(self) -> str:
        return "\n".join(self.lines) + "\n"

    def write(self, folder: Path) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        for name, content in self.files.items():
            if isinstance(content, Mesh):
                content.to_stl(folder / name, ascii=True)
            else:
                (folder / name).write_text(content)
        (folder / "in.demcal").write_text(self.script())
        return folder / "in.demcal"

    def execute(self, ranks: int = 1, folder: Path | None = None) -> DeckRun:
        """Write the deck and run it in ``folder`` (kept), else in a temporary folder that
        is removed once the outputs are read, or kept when LIGGGHTS fails."""
        if folder is not None:
            return self._execute(Path(folder), ranks)
        tmp = Path(tempfile.mkdtemp(prefix="demcal-liggghts-"))
        result = self._execute(tmp, ranks)  # a failure leaves the folder for the user
        shutil.rmtree(tmp, ignore_errors=True)
        return result

    def _execute(self, folder: Path, ranks: int) -> DeckRun:
        self.lines.append(f'print "{PRINT} step $(step)"')
        try:
            self.write(folder)
            out = binary.run(folder, "in.demcal", ranks)
        finally:
            self.lines.pop()
        printed, rows = {}, {}
        for m in re.finditer(rf"^{PRINT} (\S+) (\S+)\s*$", out, flags=re.M):
            printed[m.group(1)] = float(m.group(2))
        for m in re.finditer(rf"^{PRINT}> (\S+) (.+?)\s*$", out, flags=re.M):
            rows.setdefault(m.group(1), []).append([float(v) for v in m.group(2).split()])
        series = {k: np.array(v) for k, v in rows.items()}
        dumps = {p.stem: read_dump(p) for p in folder.glob("*.dump")}
        return DeckRun(out, folder, printed, series, dumps, int(printed.get("step", 0)),
                       self.dt)
