"""``CampaignResult``: the schema of a campaign's results.json, its one writer and reader.

The campaign rewrites it after every stage (``complete`` false until the end, so a campaign
still running or killed leaves the stages done so far); the report, the export and the CLI
read it through ``CampaignResult.read``. A file of an earlier demcal loads (its run counts
moved to ``runs``), or meets a ``ConfigError`` naming what is wrong.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from demcal.errors import ConfigError, config_error_from_validation
from demcal.files import read_text, write_atomic

RESULTS_FILE = "results.json"


class _Part(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PairValues(_Part):
    """One contact pair's calibrated (or starting) parameters."""

    restitution: float
    static_friction: float
    rolling_friction: float


class WallStage(_Part):
    """A wall stage: its sweep, the calibration curve and its inverse at the bench value,
    and the verification runs at the value found (``skipped``: the config's value kept)."""

    skipped: bool = False
    value: float
    levels: list[float] = []
    means: list[float] = []
    replicates: list[list[float]] = []
    response: str = ""
    curve: list[float] = []
    equation: str = ""
    r2: float | None = None
    r2_adj: float | None = None
    target: float | None = None
    verification: list[float] = []
    verification_error_percent: float | None = None


class Ascent(_Part):
    """The steepest-ascent climb: its levels (B1, B2, B3 per row), each level's mean angle of
    its standing piles (None: none stood), every pile, the best level (1-based)."""

    levels: list[list[float]]
    angles_deg: list[float | None]
    best_level: int
    piles_deg: list[list[float]] | None = None
    region_note: str | None = None


class CCD(_Part):
    factors: dict[str, tuple[float, float]]  # name -> (low, high), actual units
    kind: str
    coded: list[list[float]]
    actual: list[list[float]]
    angles_deg: list[float]
    piles_per_point: int


class Pile(BaseModel):
    """One simulated pile of the particle stage; its parameter values by name besides."""

    model_config = ConfigDict(extra="allow")

    stage: str
    replicate: int
    seed: int
    digest: str
    angle_deg: float
    collapsed: bool
    reason: str | None = None  # why it was left out of the fit
    point: int | None = None  # its CCD point (None: a refinement pile)


class AnovaRow(_Part):
    source: str
    sum_sq: float | None
    df: float | None
    mean_sq: float | None
    F: float | None
    p: float | None


class TargetValue(_Part):
    value_deg: float
    standard_error_deg: float | None
    df: float | None
    ci95_deg: list[float]


class BayesResponse(_Part):
    """One response of the bayes method: its target, tolerance, the surrogate's mean and
    its interval at the chosen point, and the fitted surrogate."""

    name: str
    target: float
    target_standard_error: float
    tolerance: float
    predicted: float
    standard_error: float
    ci95: list[float]
    surrogate: dict[str, Any]


class BayesStep(_Part):
    runs: int
    chosen_coded: list[float]
    predicted: list[float]
    half_width: list[float]
    reached: bool


class Bayes(_Part):
    """The bayes method's sequential design: its start, batch and budget, why it stopped,
    the chosen point (coded), each response, every refit."""

    initial: int
    batch: int
    budget: int
    stopped: str
    met: bool
    reached: bool
    factors: dict[str, tuple[float, float]]
    chosen_coded: list[float]
    criterion: str
    responses: list[BayesResponse]
    steps: list[BayesStep]


class PosteriorSummary(_Part):
    """The posterior of the particle parameters (bayes method): its draws' file (relative
    to the campaign folder), and each parameter's mean, std and central 95 % interval."""

    samples_file: str
    mean: dict[str, float]
    std: dict[str, float]
    ci95: dict[str, list[float]]
    effective_samples: float
    draws: int
    method: str


class Uncertainty(_Part):
    """How well the set is known. ``ci95_deg``: the simulated mean at the set (what demcal
    controls); ``total_ci95_deg``: with the bench target's standard error too (what the
    user may claim); ``information_bound_deg``: 1.96 sigma / sqrt(piles), the least
    half-width any estimate from these piles could state; ``bench_repeats``: for a target
    without repeats, the total half-width 3 and 10 bench repeats of the simulated scatter
    would give."""

    predicted_deg: float
    standard_error_deg: float
    ci95_deg: list[float]
    target: TargetValue
    rolling_friction_interval: list[float]
    rolling_friction_interval_open: list[bool]
    rule: str
    half_width_deg: float | None = None
    total_half_width_deg: float | None = None
    total_ci95_deg: list[float] | None = None
    scatter_deg: float | None = None
    piles: int | None = None
    information_bound_deg: float | None = None
    bench_repeats: dict[str, float] | None = None
    target_note: str = ""


class LiftSpeedShift(_Part):
    factor: float
    lift_speed_m_s: float
    mean_deg: float
    shift_deg: float
    shift_ci95_deg: list[float]
    rolling_friction: float
    rolling_friction_ci95: list[float]
    beyond_interval: bool


class LiftSpeedCheck(_Part):
    """The calibrated rolling friction at half and at double the lift speed."""

    lift_speed_m_s: float
    piles: int
    slope_deg_per_unit: float
    speeds: list[LiftSpeedShift]
    rule: str


class RefinementStep(_Part):
    runs: int
    solution_coded: list[float]
    predicted_deg: float
    half_width_deg: float | None
    df: int | float | None


class Refinement(_Part):
    stopped: str
    met: bool
    tolerance_deg: float
    half_width_deg: float | None
    budget: int
    added: int
    steps: list[RefinementStep]


class Solution(_Part):
    actual: dict[str, float]
    coded: list[float]
    predicted_deg: float
    desirability: float
    distance_to_centre: float


class IdentifiedParameter(_Part):
    """One parameter's 95 % range among the sets consistent with the targets."""

    range: list[float]  # the range it was searched over
    interval95: list[float]
    share_of_range: float
    verdict: Literal["pinned", "weakly pinned", "free"]
    value: float  # the calibrated set's


class Identifiability(_Part):
    """Which parameters the bench tests pin (``calibration.particle.identify``)."""

    source: str
    draws: int
    parameters: dict[str, IdentifiedParameter]
    correlations: dict[str, dict[str, float]]
    sentences: list[str]


class ResponseFit(_Part):
    """One response's quadratic in a chain on several tests, and its predicted mean at the
    joint solution against its target."""

    target: float
    target_standard_error: float
    tolerance: float
    test: str
    predicted: float
    standard_error: float
    ci95: list[float]
    anova: list[AnovaRow]
    fit: dict[str, float | None]
    equation_actual: str


class JointStep(_Part):
    runs: int
    solution_coded: list[float]
    predicted: list[float]
    half_width: list[float]
    df: int | float | None


class JointRefinement(_Part):
    stopped: str
    met: bool
    tolerance: list[float]
    half_width: list[float]
    budget: int
    added: int
    steps: list[JointStep]


class JointResponses(_Part):
    """The chain on several tests: each response's fit, the joint solution's overall
    desirability (1: every target met) and the refinement of all of them together."""

    desirability: float
    by_response: dict[str, ResponseFit]
    refinement: JointRefinement


class ParticleStage(_Part):
    """The particle stage: the climb, the CCD, its fit and ANOVA, the refinement (replicated
    method), the optimum and how well the repose angle pins it. Filled in as it goes: a
    campaign stopped after the climb has ``ascent`` only."""

    skipped: bool = False
    method: Literal["paper", "replicated", "bayes"] | None = None
    ascent: Ascent | None = None
    ccd: CCD | None = None
    runs: list[Pile] = []
    excluded: list[Pile] = []
    anova: list[AnovaRow] = []
    fit: dict[str, float | None] = {}
    anova_notes: list[str] = []
    coefficients_coded: dict[str, float] = {}
    coefficients_actual: dict[str, float] = {}
    equation_actual: str = ""
    optimum: dict[str, float] | None = None
    solution_rule: str = ""
    uncertainty: Uncertainty | None = None
    lift_speed: LiftSpeedCheck | None = None
    simulations: int | None = None  # distinct runs the stage rests on
    tests: list[str] = ["repose"]  # the bench tests every design point ran
    responses: JointResponses | None = None  # the chain on several responses
    solutions: list[Solution] = []
    refinement: Refinement | None = None
    bayes: Bayes | None = None
    identifiability: Identifiability | None = None


class Verification(_Part):
    """Fresh piles at the calibrated set, as a measurement of its mean angle."""

    target_deg: float
    replicates_deg: list[float]
    mean_deg: float
    relative_error_of_mean_percent: float
    std_deg: float | None
    standard_error_deg: float | None
    ci95_deg: list[float]
    target_in_ci: bool | None
    angle: str = "repose_angle_deg"  # the simulated angle verified (the one calibrated to)
    mean_relative_error_percent: float
    responses: dict[str, dict[str, Any]] | None = None  # each further response
    predicted_deg: float
    seeds: list[int]
    digests: list[str]


class Stages(_Part):
    wall_restitution: WallStage | None = None
    wall_static_friction: WallStage | None = None
    wall_rolling_friction: WallStage | None = None
    particle: ParticleStage | None = None

    def get(self, name: str):
        return getattr(self, name, None)


class RunCounts(_Part):
    """What the results rest on and what the last invocation did."""

    distinct: int | None  # distinct simulations the results rest on, whenever they ran
    # (None: not recorded by the demcal that wrote the file)
    simulated: int  # simulated by the last invocation
    reused: int  # taken from the run store by the last invocation
    wall_time_s: float  # the last invocation's


class CampaignResult(_Part):
    """A campaign's results.json."""

    complete: bool
    material: str
    wall_material: str
    targets: dict[str, float | None]
    stages: Stages
    executor: str
    engine: str = "builtin"
    engine_version: str | None = None
    config: dict[str, Any]  # the CampaignConfig, as JSON (``campaign_config``)
    particle_wall: PairValues
    particle_particle: PairValues
    verification: Verification | None = None
    posterior: PosteriorSummary | None = None
    protocol: dict[str, Any] | None = None  # settings the bench must match, and their source
    runs: RunCounts

    @model_validator(mode="before")
    @classmethod
    def _earlier_counts(cls, raw: Any) -> Any:
        """Files before ``runs``: their top-level counts were the last invocation's."""
        if isinstance(raw, dict) and "runs" not in raw and "simulations" in raw:
            raw = dict(raw)
            raw["runs"] = {"distinct": None, "simulated": raw.pop("simulations"),
                           "reused": raw.pop("reused_runs", 0),
                           "wall_time_s": raw.pop("wall_time_s", 0.0)}
        return raw

    def campaign_config(self):
        """The config the campaign ran, validated (``CampaignConfig``)."""
        from demcal.calibration.config import CampaignConfig

        try:
            return CampaignConfig.model_validate(self.config)
        except ValidationError as err:
            raise config_error_from_validation(err, f"{RESULTS_FILE}: config") from None

    def contact_parameters(self):
        """The six parameters (``ContactParameters``): calibrated, or where a stage has not
        finished, its starting value."""
        from demcal.experiments import ContactParameters

        w, p = self.particle_wall, self.particle_particle
        try:
            return ContactParameters(
                wall_restitution=w.restitution, wall_static_friction=w.static_friction,
                wall_rolling_friction=w.rolling_friction, restitution=p.restitution,
                static_friction=p.static_friction, rolling_friction=p.rolling_friction)
        except ValidationError as err:
            raise config_error_from_validation(err, RESULTS_FILE) from None

    def write(self, out: str | Path) -> Path:
        path = Path(out) / RESULTS_FILE
        write_atomic(path, json.dumps(self.model_dump(mode="json", exclude_none=False),
                                      indent=2))
        return path

    @classmethod
    def read(cls, out: str | Path) -> CampaignResult:
        """OUT/results.json; a missing, foreign, damaged or unreadable file raises
        ``ConfigError`` naming what is wrong."""
        out = Path(out)
        path = out / RESULTS_FILE
        if out.exists() and not out.is_dir():
            raise ConfigError(f"{out}: not a folder, expected a campaign's output folder")
        if not path.exists() and not path.is_symlink():
            raise ConfigError(f"{out}: no results.json (not a campaign folder, or its first "
                              "stage has not finished)")
        try:
            raw = json.loads(read_text(path, "a campaign's results.json"))
        except ValueError as err:
            raise ConfigError(f"{path}: not valid JSON ({err})") from None
        if not isinstance(raw, dict):
            raise ConfigError(f"{path}: a JSON {type(raw).__name__}, expected the object a "
                              "campaign writes")
        if "complete" not in raw and "config" in raw:
            raise ConfigError(f"{path}: written by an earlier demcal without the report's "
                              "data; run `demcal calibrate` on this folder again to refresh "
                              "it")
        missing = [k for k in ("complete", "config", "particle_wall", "particle_particle",
                               "stages") if k not in raw]
        if missing:
            raise ConfigError(f"{path}: not a demcal results file (missing "
                              f"{', '.join(missing)})")
        try:
            return cls.model_validate(raw)
        except ValidationError as err:
            raise config_error_from_validation(err, str(path)) from None
