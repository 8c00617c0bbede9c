"""A campaign's config: one TOML file, validated before any simulation starts. The default
is the paper's SN29 campaign; ``quick()`` the same chain with fewer, coarser runs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from demcal.errors import ConfigError, config_error_from_validation
from demcal.experiments.engines import ENGINES, EngineName
from demcal.io.tables import read_toml

MAX_WORKERS = 1024
QUICK_BUDGET = 64  # --quick: particle-stage simulations (docs/benchmarks.md: its choice)
STAGES = ("wall_restitution", "wall_static_friction", "wall_rolling_friction", "particle")
Replicates = Annotated[int, Field(ge=1, le=1000)]
Angle = Annotated[float, Field(gt=0, lt=90)]


BUDGET, BAYES_BUDGET = 150, 75  # particle-stage simulations (bayes: half the chain's)
QUICK_BAYES_BUDGET = 32
MAX_SWEEP_LEVELS = 200
# the domains of the contact parameters a campaign varies (as ContactParameters checks them)
DOMAINS = {"restitution": (lambda v: 0 < v <= 1, "in (0, 1]"),
           "static_friction": (lambda v: v >= 0, ">= 0"),
           "rolling_friction": (lambda v: v >= 0, ">= 0")}


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Sweep(_Section):
    """A single-factor sweep from ``start`` to ``stop`` in ``step``, ``replicates`` each."""

    start: float
    stop: float
    step: Annotated[float, Field(gt=0)]
    replicates: Replicates = 3

    @model_validator(mode="after")
    def _order(self) -> Sweep:
        if not self.stop > self.start:
            raise ValueError(f"stop {self.stop} must exceed start {self.start}")
        span = (self.stop - self.start) / self.step
        if span + 1 > MAX_SWEEP_LEVELS:
            raise ValueError(f"step {self.step} makes {span + 1:.3g} levels from {self.start} "
                             f"to {self.stop}; at most {MAX_SWEEP_LEVELS} levels")
        if abs(span - round(span)) > 1e-9 * max(span, 1.0):
            raise ValueError(f"step {self.step} does not divide {self.start}..{self.stop} "
                             "into whole levels")
        if round(span) + 1 < 4:
            raise ValueError(f"step {self.step} makes {round(span) + 1} levels from "
                             f"{self.start} to {self.stop}; the quadratic curve needs at least "
                             "4 levels to be tested")
        return self

    @property
    def levels(self) -> int:
        return round((self.stop - self.start) / self.step) + 1


class WallConfig(_Section):
    """Particle-wall stages (paper: Tables 1-3), each a sweep, a quadratic curve and its
    inverse at the bench measurement, then ``verification_replicates`` runs there."""

    restitution: Sweep = Sweep(start=0.40, stop=0.60, step=0.05)
    static_friction: Sweep = Sweep(start=0.35, stop=0.60, step=0.05)
    rolling_friction: Sweep = Sweep(start=0.02, stop=0.07, step=0.01)
    verification_replicates: Replicates = 3


ANGLES = ("repose_angle_azimuthal_deg", "repose_angle_deg", "repose_angle_image_deg")
# the simulated angle of each angle_method
ANGLE_OF = {"azimuths": "repose_angle_azimuthal_deg", "slab": "repose_angle_deg",
            "photo": "repose_angle_image_deg"}
# what the particle stage can calibrate to: (the bench test that measures it, the key of
# its result, its unit); the repose fill gives the pile's height and the bulk density too
RESPONSES = {"repose_angle_azimuthal_deg": ("repose", "repose_angle_azimuthal_deg", "deg"),
             "repose_angle_deg": ("repose", "repose_angle_deg", "deg"),
             "repose_angle_image_deg": ("repose", "repose_angle_image_deg", "deg"),
             "pile_height_mm": ("repose", "pile_height_mm", "mm"),
             "bulk_density_kg_m3": ("repose", "bulk_density_kg_m3", "kg/m3"),
             "discharge_rate_kg_s": ("discharge", "discharge_rate_kg_s", "kg/s"),
             "particle_restitution": ("collision", "restitution", "-")}
# a response's bench value among the bench measurements' derived quantities (in SI, the
# response's unit)
BENCH_QUANTITY = {"bulk_density_kg_m3": "bulk_density", "discharge_rate_kg_s": "discharge_rate",
                  "particle_restitution": "particle_restitution"}


class Response(_Section):
    """A bench-test result the particle stage calibrates to: ``name`` (``RESPONSES``), its
    bench ``target`` (one value, its repeats, or a mean with ``std`` and ``n``; default: a
    repose angle's is the campaign's repose target, a bulk density's, discharge rate's or
    grain-on-grain restitution's the bench measurements' repeats) and ``tolerance``, the
    stop rule's half-width on its mean (an angle's default: ``tolerance_deg``)."""

    name: Literal["repose_angle_azimuthal_deg", "repose_angle_deg", "repose_angle_image_deg",
                  "pile_height_mm", "bulk_density_kg_m3", "discharge_rate_kg_s",
                  "particle_restitution"]
    target: Annotated[float, Field(gt=0)] | list[Annotated[float, Field(gt=0)]] | None = None
    std: Annotated[float, Field(gt=0)] | None = None
    n: Annotated[int, Field(ge=2)] | None = None
    tolerance: Annotated[float, Field(gt=0)] | None = None

    @model_validator(mode="after")
    def _complete(self) -> Response:
        unit = RESPONSES[self.name][2]
        if self.name not in ANGLES and self.tolerance is None:
            raise ValueError(f"response {self.name}: give its tolerance (in {unit})")
        if self.name not in (*ANGLES, *BENCH_QUANTITY) and self.target is None:
            raise ValueError(f"response {self.name}: give its target (in {unit})")
        if (self.std is None) != (self.n is None):
            raise ValueError(f"response {self.name}: std and n go together")
        if self.std is not None and not isinstance(self.target, float):
            raise ValueError(f"response {self.name}: std and n need target as one number, "
                             "the mean")
        if isinstance(self.target, list) and not self.target:
            raise ValueError(f"response {self.name}: target = []: give at least one value")
        return self

    @property
    def experiment(self) -> str:
        """The bench test that measures it."""
        return RESPONSES[self.name][0]

    @property
    def key(self) -> str:
        """Its key in that test's result."""
        return RESPONSES[self.name][1]

    def bench_target(self):
        """The target as a ``rsm.Target`` (None: not given here)."""
        from demcal.rsm.refine import Target

        if self.target is None:
            return None
        if isinstance(self.target, list):
            return Target.of(self.target)
        return Target.from_summary(self.target, self.std, self.n or 1)


class ParticleConfig(_Section):
    """Particle-particle stage (paper: Tables 4-8): steepest ascent over the three ranges
    in ``levels`` levels, a CCD around the best level, quadratic model, optimisation to the
    measured repose angle, verification.

    ``method = "replicated"`` (default) calibrates the mean pile: ``replicates`` piles at
    every ascent level, CCD run and refinement point, on one common set of seeds; the
    quadratic is fitted on every pile (collapsed piles left out, with the reason); a
    refinement stage adds runs in batches of ``batch`` near the solution until the 95 %
    interval of its predicted mean is within ±``tolerance_deg`` or the stage has used
    ``budget`` simulations (verification included); ``verification_replicates`` fresh
    piles verify it (default 10). ``method = "paper"`` is the paper's chain exactly: one
    pile per point, no refinement, 5 verification runs by default.

    ``method = "bayes"``: ``initial`` piles of a Sobol design over the ranges, then batches
    (``batch``, default the executor's workers) where a Gaussian-process surrogate best
    resolves the parameters that reproduce the targets (``demcal.bayes``), one fresh seed
    a pile, until the 95 % interval of each response's predicted mean at the chosen point
    is within its tolerance or the stage has used ``budget`` simulations (default 75,
    verification included); then the posterior of the three parameters. ``responses``:
    what it calibrates to (default: the repose angle of ``angle_method``).

    ``responses`` (replicated and bayes): the bench tests' results calibrated to, each with
    its target and tolerance; a repose angle among them. Every design point then runs each
    test they need once (a repose fill also gives the bulk density and pile height), the
    chain fits a quadratic per response and meets them jointly (Derringer-Suich
    desirability), the bayes method's likelihood is the product over them. ``budget``
    counts the stage's repose piles; the other tests' runs come on top."""

    method: Literal["replicated", "paper", "bayes"] = "replicated"
    restitution: tuple[float, float] = (0.15, 0.75)
    static_friction: tuple[float, float] = (0.20, 0.50)
    rolling_friction: tuple[float, float] = (0.02, 0.20)
    levels: Annotated[int, Field(ge=3, le=20)] = 7
    ccd: Literal["rotatable", "face", "inscribed"] = "rotatable"
    center_points: Annotated[int, Field(ge=1, le=20)] = 6
    replicates: Replicates | None = None
    tolerance_deg: Annotated[float, Field(gt=0, le=10)] = 0.5
    budget: Annotated[int, Field(ge=1, le=100_000)] | None = None
    batch: Annotated[int, Field(ge=1, le=1000)] | None = None
    initial: Annotated[int, Field(ge=4, le=10_000)] = 16
    responses: list[Response] | None = None
    verification_replicates: Replicates | None = None
    # piles at half and at double the lift speed, on the verification's seeds: how far the
    # calibrated rolling friction moves with the one protocol setting the paper leaves open
    # (default: as many as the verification's; 0: none)
    lift_speed_piles: Annotated[int, Field(ge=0, le=1000)] | None = None
    # the simulated angle calibrated to: the slab method over 36 azimuths (the mean of the
    # paper's four directions, with a fifth less scatter: docs/benchmarks.md), the four
    # directions alone (the paper's), or the photo method on silhouettes, as a bench angle
    # measured from photos is (docs/validation.md); every result keeps all it measured
    angle_method: Literal["azimuths", "slab", "photo"] = "azimuths"

    @property
    def piles(self) -> int:
        """Piles per design point."""
        return 1 if self.method in ("paper", "bayes") else (self.replicates or 2)

    @property
    def simulation_budget(self) -> int:
        """The most simulations of the stage: ``budget``, or 150 (replicated; bayes: 75,
        half of it)."""
        return self.budget or (BAYES_BUDGET if self.method == "bayes" else BUDGET)

    @property
    def refinement_batch(self) -> int:
        return self.batch or 10

    def calibrated_responses(self) -> list[Response]:
        """The responses calibrated to: ``responses``, or the repose angle alone."""
        return self.responses or [Response(name=ANGLE_OF[self.angle_method])]

    def tolerance(self, response: Response) -> float:
        return response.tolerance or self.tolerance_deg

    @property
    def verification_piles(self) -> int:
        return self.verification_replicates or (5 if self.method == "paper" else 10)

    @property
    def lift_speed_check_piles(self) -> int:
        return self.verification_piles if self.lift_speed_piles is None else \
            self.lift_speed_piles

    def planned(self, factors: int = 3) -> int:
        """Simulations of the climb, the CCD and the verification (before refinement)."""
        ccd = 2 ** factors + 2 * factors + self.center_points
        return (self.levels + ccd) * self.piles + self.verification_piles

    @model_validator(mode="after")
    def _method(self) -> ParticleConfig:
        if self.method == "paper" and self.replicates not in (None, 1):
            raise ValueError(f"replicates = {self.replicates}: the paper method runs each "
                             'point once; replicates are for method = "replicated"')
        # by value: a dumped config carries every default
        if self.method != "bayes" and self.initial != ParticleConfig.model_fields[
                "initial"].default:
            raise ValueError('initial: for method = "bayes" only')
        if self.method == "paper" and self.responses is not None:
            raise ValueError('responses: the paper method fits the repose angle alone; '
                             'several responses are for method = "replicated" or "bayes"')
        names = [r.name for r in self.calibrated_responses()]
        if len(set(names)) < len(names):
            raise ValueError(f"responses {names}: each response once")
        if not any(n in ANGLES for n in names):
            raise ValueError(f"responses {names}: include a repose angle ("
                             f"{' or '.join(ANGLES)}); the climb and the verification "
                             "measure it")
        if self.method == "bayes":
            from demcal.bayes.sequential import start_runs

            need = start_runs(self.initial) + self.verification_piles
            if need > self.simulation_budget:
                raise ValueError(f"budget = {self.simulation_budget}: the Sobol start "
                                 f"(initial = {self.initial}: {start_runs(self.initial)} runs "
                                 "with its twins) and the verification "
                                 f"({self.verification_piles}) need {need}; raise budget or "
                                 "lower initial")
        if self.method == "replicated" and self.planned() > self.simulation_budget:
            raise ValueError(
                f"budget = {self.simulation_budget}: the climb ({self.levels} levels), the CCD "
                f"and the verification alone need {self.planned()} simulations at {self.piles} "
                "piles a point; raise budget or lower replicates, levels or center_points")
        return self


class Targets(_Section):
    """Bench values to calibrate to; by default the means of the bench measurements."""

    rebound_height_mm: Annotated[float, Field(gt=0)] | None = None
    slide_angle_deg: Annotated[float, Field(gt=0, lt=90)] | None = None
    roll_angle_deg: Annotated[float, Field(gt=0, lt=90)] | None = None
    # the bench repose angle: one value, its repeats (a list), or a mean with
    # repose_angle_std_deg and repose_angle_n; the repeats' standard error enters the
    # calibrated set's interval
    repose_angle_deg: Angle | list[Angle] | None = None
    repose_angle_std_deg: Annotated[float, Field(gt=0)] | None = None
    repose_angle_n: Annotated[int, Field(ge=2)] | None = None
    repose_photos: list[str] | None = None  # side photos of the bench pile, measured instead
    # the bench's cylinder lift speed: the simulated lift runs at it (the angle moves by
    # degrees per factor of 2 in speed); not given, the repose test's default runs and the
    # report says so
    repose_lift_speed_m_s: Annotated[float, Field(gt=0, le=10)] | None = None
    repose_photo_pile: Literal["auto", "darker", "lighter"] = "auto"

    @model_validator(mode="after")
    def _one_repose_target(self) -> Targets:
        if self.repose_photos is not None and self.repose_angle_deg is not None:
            raise ValueError("give repose_angle_deg or repose_photos, not both")
        if self.repose_photos is not None and not self.repose_photos:
            raise ValueError("repose_photos = []: give at least one photo")
        if isinstance(self.repose_angle_deg, list) and not self.repose_angle_deg:
            raise ValueError("repose_angle_deg = []: give at least one value")
        spread = (self.repose_angle_std_deg is None, self.repose_angle_n is None)
        if spread[0] != spread[1]:
            raise ValueError("repose_angle_std_deg and repose_angle_n go together")
        if not spread[0] and not isinstance(self.repose_angle_deg, float):
            raise ValueError("repose_angle_std_deg and repose_angle_n need repose_angle_deg "
                             "as one number, the mean")
        return self

    def repose_target(self):
        """The repose target as a ``rsm.Target`` (None when not given here)."""
        from demcal.rsm.refine import Target

        v = self.repose_angle_deg
        if v is None:
            return None
        if isinstance(v, list):
            return Target.of(v)
        return Target.from_summary(v, self.repose_angle_std_deg, self.repose_angle_n or 1)


class ExecutorConfig(_Section):
    """Where the runs go. ``timeout_s``: how long to wait for a Dask scheduler."""

    kind: Literal["serial", "processes", "dask"] = "processes"
    workers: Annotated[int, Field(ge=1, le=MAX_WORKERS)] | None = None
    address: str | None = None
    timeout_s: Annotated[float, Field(gt=0, le=3600)] = 30.0


class CampaignConfig(_Section):
    """The whole campaign. ``material``: a built-in name, a record file, or
    ``"measurements"`` (the record derived from the bench measurements: diameter, density,
    Poisson's ratio, modulus). ``measurements``: a bench-measurement file (default: the
    material's built-in bench data); ``skip``: stages to leave out (their parameters then
    come from the built-in interaction records); ``experiments``: config overrides per
    experiment (drop, slide, roll, repose), e.g. ``repose = {lift_speed_m_s = 0.01}``."""

    material: str = "soybean_sn29"
    wall_material: str = "acrylic"
    measurements: str | None = None
    seed: Annotated[int, Field(ge=0)] = 0
    skip: tuple[str, ...] = ()
    targets: Targets = Targets()
    wall: WallConfig = WallConfig()
    particle: ParticleConfig = ParticleConfig()
    experiments: dict[Literal["drop", "slide", "roll", "repose", "discharge", "collision"],
                      dict[str, Any]] = {}
    executor: ExecutorConfig = ExecutorConfig()
    # the engine every test runs on: demcal's own, or LIGGGHTS on mpi_ranks MPI ranks each
    engine: EngineName = "builtin"
    mpi_ranks: Annotated[int, Field(ge=1, le=4096)] = 1

    @model_validator(mode="after")
    def _stages(self) -> CampaignConfig:
        bad = [s for s in self.skip if s not in STAGES]
        if bad:
            raise ValueError(f"skip {bad}: allowed {', '.join(STAGES)}")
        if self.material == "measurements" and not self.measurements:
            raise ValueError('material = "measurements" needs a measurements file')
        for name, (inside, allowed) in DOMAINS.items():  # every level a run will use
            sweep = getattr(self.wall, name)
            lo, hi = getattr(self.particle, name)
            if not lo < hi:
                raise ValueError(f"particle.{name} = [{lo}, {hi}]: the high end must exceed "
                                 "the low end")
            for where, ends in ((f"wall.{name}", (sweep.start, sweep.stop)),
                                (f"particle.{name}", (lo, hi))):
                if not all(inside(v) for v in ends):
                    raise ValueError(f"{where} from {ends[0]} to {ends[1]}: "
                                     f"{name.replace('_', ' ')} must be {allowed}")
        given = self.experiments.get("repose", {}).get("lift_speed_m_s")
        bench = self.targets.repose_lift_speed_m_s
        if given is not None and bench is not None and given != bench:
            raise ValueError(f"experiments.repose.lift_speed_m_s = {given} and "
                             f"targets.repose_lift_speed_m_s = {bench}: the simulated lift "
                             "runs at the bench's speed; give one of them")
        run_on = ENGINES[self.engine]
        if not run_on.mpi and self.mpi_ranks != 1:
            raise ValueError(f"mpi_ranks = {self.mpi_ranks}: MPI is for engine = 'liggghts'")
        for name, low in (("wall.restitution.start", self.wall.restitution.start),
                          ("particle.restitution", self.particle.restitution[0])):
            if low <= run_on.min_restitution:  # said before any run
                raise ValueError(f"{name} = {low}: engine = {self.engine!r} needs "
                                 f"restitution > {run_on.min_restitution}")
        return self

    def experiment_config(self, name: str) -> dict[str, Any]:
        p = self.particle
        photo = p.angle_method == "photo" or any(
            r.name == "repose_angle_image_deg" for r in p.calibrated_responses())
        extra = {"image_method": True} if name == "repose" and photo else {}
        if name == "repose" and self.targets.repose_lift_speed_m_s is not None:
            extra["lift_speed_m_s"] = self.targets.repose_lift_speed_m_s
        run = {"engine": self.engine, **({"mpi_ranks": self.mpi_ranks}
                                          if ENGINES[self.engine].mpi else {})}
        return {"material": self.material, "wall_material": self.wall_material, **run,
                **extra, **self.experiments.get(name, {})}

    def quick(self) -> CampaignConfig:
        """The same chain, fewer and coarser runs: 4-level sweeps without replicates, faster
        tilts, a 5-level climb and a face-centred CCD with 2 centre points, 2 piles a point,
        a particle budget of ``QUICK_BUDGET`` simulations with 5 verification piles (the
        paper method: single runs and 3 verification runs); the repose test as in the full
        campaign (bayes: a Sobol start of at most 12 and a budget of ``QUICK_BAYES_BUDGET``).
        A first look in minutes: its interval is wider than the full campaign's."""
        w, p = self.wall, self.particle

        def four(sw: Sweep) -> Sweep:  # four levels: the fewest a quadratic can be tested on
            return sw.model_copy(update={"replicates": 1, "step": (sw.stop - sw.start) / 3})

        ex = {k: dict(v) for k, v in self.experiments.items()}
        ex.setdefault("slide", {}).update(tilt_rate_deg_s=4.0, start_angle_deg=15.0)
        ex.setdefault("roll", {}).update(tilt_rate_deg_s=2.0)
        return self.model_copy(update={
            "wall": w.model_copy(update={
                "restitution": four(w.restitution), "static_friction": four(w.static_friction),
                "rolling_friction": four(w.rolling_friction), "verification_replicates": 1}),
            "particle": p.model_copy(update=(
                {"levels": 5, "ccd": "face", "center_points": 2, "verification_replicates": 3}
                if p.method == "paper" else
                {"initial": min(p.initial, 12), "budget": QUICK_BAYES_BUDGET,
                 "verification_replicates": 5} if p.method == "bayes" else
                {"levels": 5, "ccd": "face", "center_points": 2, "replicates": 2,
                 "budget": QUICK_BUDGET, "verification_replicates": 5})),
            "experiments": ex})


def load_campaign(path: str | Path | None) -> CampaignConfig:
    """The campaign of a TOML file, or the built-in SN29 one (None)."""
    if path is None:
        return CampaignConfig()
    raw = read_toml(path)
    try:
        return CampaignConfig.model_validate(raw)
    except ValidationError as err:
        raise config_error_from_validation(err, str(path)) from None


TEMPLATE = '''# demcal calibration campaign. Every field is optional; the defaults are the paper's
# SN29 campaign (Chen et al. 2024). Run: demcal calibrate this.toml --out results/
material = "soybean_sn29"        # a built-in name, a material TOML path, or "measurements"
                                 # (the record derived from the measurements below)
wall_material = "acrylic"
# measurements = "my_bench.toml"  # raw bench repeats (see examples/measurements/README.md)
seed = 0
skip = []                        # any of: wall_restitution, wall_static_friction,
                                 #         wall_rolling_friction, particle

engine = "builtin"               # or "liggghts" (the Debian package; its rolling laws:
                                 # epsd by default, cdt_relative, epsd2)
# mpi_ranks = 4                  # LIGGGHTS: MPI ranks per simulation

[targets]                        # default: the means of the bench measurements
# rebound_height_mm = 59.93
# slide_angle_deg = 26.397
# roll_angle_deg = 2.375
repose_angle_deg = 22.5         # or its repeats: [22.1, 22.9, 22.5], or a mean with
                                 # repose_angle_std_deg = 0.6 and repose_angle_n = 3
# repose_photos = ["front.jpg", "side.jpg"]   # instead: measured from the bench photos
#                                               (demcal measure shows what it sees)
repose_lift_speed_m_s = 0.01    # the bench cylinder's lift speed: the simulated lift
                                 # runs at it (the angle moves by ~5 deg per factor of 2);
                                 # say what your bench did

[wall]                           # particle-wall sweeps (paper Tables 1-3)
restitution = {start = 0.40, stop = 0.60, step = 0.05, replicates = 3}
static_friction = {start = 0.35, stop = 0.60, step = 0.05, replicates = 3}
rolling_friction = {start = 0.02, stop = 0.07, step = 0.01, replicates = 3}
verification_replicates = 3

[particle]                       # particle-particle: climb, CCD, optimum (Tables 4-8)
method = "replicated"            # the mean pile: replicates, each its own seed, refinement;
                                 # or "paper": one pile a point, exactly the paper's chain;
                                 # or "bayes": a Gaussian-process surrogate, sequential
                                 # batches, the posterior of B1, B2, B3 (half the runs)
restitution = [0.15, 0.75]
static_friction = [0.20, 0.50]
rolling_friction = [0.02, 0.20]
levels = 7
ccd = "rotatable"                # rotatable, face or inscribed
center_points = 6
# replicates = 2                 # piles per ascent level, CCD run (paper method: 1)
tolerance_deg = 0.5              # refinement stops at this 95 % half-width of the mean
# budget = 150                   # most simulations of the whole particle stage (bayes: 75)
# batch = 10                     # piles between refits (bayes: the executor's workers)
# initial = 16                   # bayes: the Sobol start
# responses = [{name = "repose_angle_deg"},   # what it calibrates to (replicated,
#              {name = "discharge_rate_kg_s", tolerance = 0.003},      # bayes); also
#              {name = "particle_restitution", tolerance = 0.01}]     # bulk_density_kg_m3,
#              # pile_height_mm, repose_angle_image_deg; target: a value, its repeats, or
#              # a mean with std and n (default: the measurements' discharge, collision
#              # and bulk_density repeats); each design point runs each test once
angle_method = "azimuths"        # the slab angle over 36 azimuths; "slab": the paper's 4
                                 # directions; "photo": silhouettes as bench photos are
# verification_replicates = 10   # fresh piles at the calibrated set (paper method: 5)
# lift_speed_piles = 10          # piles at half and double the lift speed (0: none)

[experiments]                    # settings of each virtual bench test
# repose = {rolling_model = "standard"}
# slide = {tilt_rate_deg_s = 1.0}
# discharge = {container = "hopper"}   # the silo and orifice: the measurements' [discharge]

[executor]
kind = "processes"               # serial, processes or dask
# workers = 2
# address = "tcp://scheduler:8786"   # dask: an existing cluster's scheduler
# timeout_s = 30                # dask: seconds to wait for that scheduler
'''


def validate_toml_text(text: str, source: str) -> CampaignConfig:
    """Validate campaign TOML given as text (used for the template's self-check)."""
    import tomllib

    try:
        return CampaignConfig.model_validate(tomllib.loads(text))
    except (ValidationError, tomllib.TOMLDecodeError) as err:
        if isinstance(err, ValidationError):
            raise config_error_from_validation(err, source) from None
        raise ConfigError(f"{source}: not valid TOML ({err})") from None
