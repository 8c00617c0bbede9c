"""The bad-input corpus: every command and file type, each case refused the same way.

Each case asserts the command line's contract for bad input: exit code 2, exactly one line
on stderr starting ``error:``, that line naming what is wrong (``needle``), no traceback,
and no work started: a simulation, an executor's pool or a written output refuses to run
here (``no_work``). The cases are the failure classes of a careless user: output paths,
numbers that are floats but not sane inputs, a campaign bad in a later stage, corrupt and
hostile files, names that reach the file system, and messages that must keep the reason.

Placeholders in the arguments: ``{t}`` the case's own folder (files named in ``files`` are
written there), ``{s}`` a shared folder of hostile files (``hostile``), ``{ro}`` a folder
nobody may write (``/sys``, where even root cannot create files).
"""

from __future__ import annotations

import os
import signal
import socket
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from demcal.cli import app

runner = CliRunner()
READ_ONLY = "/sys"  # sysfs: no new files there, not even for root


class WorkStarted(Exception):
    """Raised by anything that would start work: a case that gets here fails."""


@pytest.fixture
def no_work(monkeypatch):
    from demcal.calibration import campaign, executors
    from demcal.engine.simulation import Simulation
    from demcal.experiments.base import Experiment

    def refuse(what):
        def _refuse(*args, **kwargs):
            raise WorkStarted(what)
        return _refuse

    monkeypatch.setattr(Experiment, "run", refuse("a simulation started"))
    monkeypatch.setattr(Simulation, "__init__", refuse("a simulation was built"))
    for cls in (executors.SerialExecutor, executors.ProcessExecutor, executors.DaskExecutor):
        monkeypatch.setattr(cls, "__init__", refuse(f"a {cls.name} executor was started"))
    monkeypatch.setattr(campaign.Campaign, "run", refuse("the campaign started"))


@pytest.fixture(scope="session")
def hostile(tmp_path_factory) -> Path:
    """Files no command should trust."""
    from PIL import Image

    s = tmp_path_factory.mktemp("hostile")
    rng = np.random.default_rng(0)
    (s / "folder").mkdir()
    (s / "folder.png").mkdir()
    (s / "folder.toml").mkdir()
    (s / "folder.csv").mkdir()
    (s / "binary.bin").write_bytes(rng.bytes(4096))
    (s / "binary.json").write_bytes(rng.bytes(4096))
    (s / "binary.toml").write_bytes(rng.bytes(4096))
    (s / "binary.csv").write_bytes(rng.bytes(4096))
    (s / "binary.png").write_bytes(rng.bytes(4096))
    (s / "empty.png").write_bytes(b"")
    (s / "empty.csv").write_bytes(b"")
    (s / "a_file").write_text("not a folder\n")
    for name in ("zero.toml", "zero.csv", "zero.json", "zero.png"):
        (s / name).symlink_to("/dev/zero")
    # a 12000 x 12000 PNG: 144 megapixels from a file of a few hundred kB
    Image.new("1", (12000, 12000)).save(s / "bomb.png")
    for name, text in (("list", "[]"), ("object", "{}"), ("config_only", '{"config": 3}')):
        (s / f"results_{name}").mkdir()
        (s / f"results_{name}" / "results.json").write_text(text)
    (s / "results_binary").mkdir()
    (s / "results_binary" / "results.json").write_bytes(rng.bytes(4096))
    (s / "results_zero").mkdir()
    (s / "results_zero" / "results.json").symlink_to("/dev/zero")
    (s / "store_garbage").mkdir()
    (s / "store_garbage" / "runs.sqlite").write_bytes(rng.bytes(8192))
    (s / "store_folder").mkdir()
    (s / "store_folder" / "runs.sqlite").mkdir()
    (s / "calibrated_list.json").write_text("[1, 2]")
    return s


@dataclass
class Case:
    id: str
    args: list[str]
    needle: str
    files: dict[str, str] = field(default_factory=dict)


def C(id, args, needle, **files):  # a table row
    return Case(id, args.split() if isinstance(args, str) else args, needle,
                {k.replace("__", "."): v for k, v in files.items()})


# a particle record with axes, and a template member to append
BEAN = ('name = "bean"\nkind = "particle"\ndensity_kg_m3 = 1250\npoisson_ratio = 0.3\n'
        "youngs_modulus_mpa = 100\n[particle]\ndiameter_mm = 7\nlength_mm = 8\n"
        "width_mm = 7\nthickness_mm = 6\n")
MEMBER = "[[particle.template.member]]\nx_mm = {x}\ny_mm = 0\nz_mm = 0\nradius_mm = {r}\n"

GOOD_DESIGN = "x,y\n" + "".join(f"{a},{b}\n" for a, b in
                                 [(0, 1), (1, 2), (2, 2), (3, 5), (1, 1), (2, 3)])
MEASURED = "section,field,value\nmaterial,name,lot\n"

CASES = [
    # ------------------------------------------------------------- properties
    C("properties-missing", "properties -m {t}/nope.toml", "nope.toml: file not found"),
    C("properties-folder", "properties -m {s}/folder.toml", "is a folder"),
    C("properties-zero", "properties -m {s}/zero.toml", "not a regular file"),
    C("properties-zero-csv", "properties -m {s}/zero.csv", "not a regular file"),
    C("properties-binary", "properties -m {s}/binary.toml", "binary.toml: not UTF-8 text"),
    C("properties-binary-csv", "properties -m {s}/binary.csv", "binary.csv"),
    C("properties-empty-csv", "properties -m {s}/empty.csv", "empty CSV file"),
    C("properties-suffix", "properties -m {s}/binary.bin", "unknown measurement file type"),
    C("properties-no-measurements", "properties -m {t}/m.toml", "holds no measurements",
      m__toml='name = "empty_one"\n'),
    C("properties-bad-header", "properties -m {t}/m.csv", "header", m__csv="a,b,c\n1,2,3\n"),
    C("properties-nan", "properties -m {t}/m.csv", "density.density_kg_m3 = 'nan'",
      m__csv=MEASURED + "density,density_kg_m3,nan\n"),
    C("properties-inf", "properties -m {t}/m.csv", "density.density_kg_m3 = 'inf'",
      m__csv=MEASURED + "density,density_kg_m3,inf\n"),
    C("properties-toml-inf", "properties -m {t}/m.toml", "density.density_kg_m3",
      m__toml='name = "lot"\n[density]\ndensity_kg_m3 = [inf]\n'),
    C("properties-write-folder", "properties --write-material {s}/folder",
      "--write-material"),
    C("properties-write-missing-folder", "properties --write-material {t}/no/such/m.toml",
      "folder does not exist"),
    C("properties-write-read-only", "properties --write-material {ro}/m.toml",
      "cannot write"),
    C("properties-write-under-file", "properties --write-material {s}/a_file/m.toml",
      "not a folder"),
    # ------------------------------------------------------------- experiment: names, options
    C("experiment-unknown", "experiment fly",
      "allowed: drop, slide, roll, repose, discharge, collision"),
    C("experiment-seed-negative", "experiment drop --seed -1", "--seed -1"),
    C("experiment-replicates-0", "experiment drop --replicates 0", "--replicates 0"),
    C("experiment-replicates-huge", "experiment drop --replicates 1000000000",
      "--replicates 1000000000"),
    C("experiment-vtk-every-0", "experiment repose --vtk-every 0", "--vtk-every 0"),
    C("experiment-vtk-file", "experiment repose --vtk {s}/a_file", "--vtk"),
    C("experiment-vtk-read-only", "experiment repose --vtk {ro}/vtk", "cannot write"),
    C("experiment-pile-missing-folder", "experiment repose --pile-csv {t}/no/pile.csv",
      "folder does not exist"),
    C("experiment-pile-folder", "experiment repose --pile-csv {s}/folder", "--pile-csv"),
    C("experiment-pile-drop", "experiment drop --pile-csv {t}/pile.csv", "repose"),
    C("discharge-orifice-wide", "experiment discharge --orifice-diameter-mm 120",
      "orifice_diameter_mm = 120"),
    C("discharge-orifice-narrow", "experiment discharge --orifice-diameter-mm 10",
      "orifice_diameter_mm = 10"),
    C("discharge-window", "experiment discharge --fit-from 0.6 --fit-to 0.65", "fit_from"),
    C("discharge-container", "experiment discharge --container cone", "container"),
    C("discharge-angle", "experiment discharge --container hopper --hopper-half-angle-deg 80",
      "hopper_half_angle_deg"),
    C("discharge-hopper-shallow", "experiment discharge --container hopper "
      "--hopper-half-angle-deg 10 --fill-height-mm 50", "fill_height_mm = 50"),
    C("experiment-vtk-liggghts", "experiment drop --engine liggghts --vtk {t}/vtk", "--vtk"),
    C("experiment-option-unknown", "experiment drop --colour red", "option --colour"),
    C("experiment-option-dangling", "experiment drop --e", "expected --name value"),
    C("experiment-option-bare", "experiment drop 0.5", "expected --name value"),
    C("experiment-e-nan", "experiment drop --e nan", "wall_restitution"),
    C("experiment-e-inf", "experiment drop --e inf", "wall_restitution"),
    C("experiment-e-high", "experiment drop --e 1.5", "wall_restitution = 1.5"),
    C("experiment-e-text", "experiment drop --e high", "--e 'high': must be a number"),
    C("experiment-B2-negative", "experiment repose --B2 -0.1", "static_friction = -0.1"),
    C("experiment-B3-inf", "experiment repose --B3 inf", "rolling_friction"),
    C("experiment-A2-nan", "experiment slide --A2 nan", "wall_static_friction"),
    C("experiment-settle-cap-inf", "experiment repose --settle-cap-s inf", "settle_cap_s"),
    C("experiment-settle-cap-nan", "experiment repose --settle-cap-s nan", "settle_cap_s"),
    C("experiment-settle-cap-negative", "experiment repose --settle-cap-s -1",
      "settle_cap_s"),
    C("experiment-lift-0", "experiment repose --lift-speed-m-s 0", "lift_speed_m_s"),
    C("experiment-lift-inf", "experiment repose --lift-speed-m-s inf", "lift_speed_m_s"),
    C("experiment-cylinder-huge", "experiment repose --cylinder-diameter-mm 1e308",
      "cylinder_diameter_mm"),
    C("experiment-cylinder-inf", "experiment repose --cylinder-diameter-mm inf",
      "cylinder_diameter_mm"),
    C("experiment-cylinder-tall", "experiment repose --cylinder-height-mm 1e9",
      "cylinder_height_mm"),
    C("experiment-plate-huge", "experiment repose --plate-size-mm 1e308", "plate_size_mm"),
    C("experiment-diameter-tiny", "experiment repose --diameter-mm 1e-6", "particles"),
    C("experiment-diameter-huge", "experiment repose --diameter-mm 100", "diameter"),
    C("experiment-diameter-std-huge", "experiment repose --diameter-std-mm 1e300",
      "diameter_std_mm"),
    C("experiment-fill-column", "experiment repose --fill-column 1e9", "fill_column"),
    C("experiment-fill-rounds-0", "experiment repose --max-fill-rounds 0",
      "max_fill_rounds"),
    C("experiment-settle-energy-inf", "experiment repose --settle-energy-j inf",
      "settle_energy_j"),
    C("experiment-clearance-nan", "experiment repose --clearance-mm nan", "clearance_mm"),
    C("experiment-time-step-0", "experiment drop --time-step-s 0", "time_step_s"),
    C("experiment-time-step-inf", "experiment drop --time-step-s inf", "time_step_s"),
    C("experiment-time-step-tiny", "experiment drop --time-step-s 1e-300", "steps"),
    C("experiment-drop-diameter-tiny", "experiment drop --diameter-mm 1e-6", "steps"),
    C("experiment-release-inf", "experiment drop --release-height-mm inf",
      "release_height_mm"),
    C("experiment-release-negative", "experiment drop --release-height-mm -3",
      "release_height_mm"),
    C("experiment-tilt-rate-inf", "experiment slide --tilt-rate-deg-s inf",
      "tilt_rate_deg_s"),
    C("experiment-tilt-rate-tiny", "experiment slide --tilt-rate-deg-s 1e-12", "steps"),
    C("experiment-max-angle-90", "experiment slide --max-angle-deg 90", "max_angle_deg"),
    C("experiment-start-above-max", "experiment roll --start-angle-deg 30", "start_angle_deg"),
    C("experiment-beans-many", "experiment slide --beans-x 1000", "beans_x"),
    C("experiment-settle-inf", "experiment slide --settle-s inf", "settle_s"),
    C("experiment-threshold-0", "experiment slide --threshold-mm 0", "threshold_mm"),
    C("experiment-engine", "experiment drop --engine fluent", "engine"),
    C("experiment-rolling-model", "experiment repose --rolling-model sticky",
      "rolling_model = 'sticky'"),
    C("experiment-mpi-builtin", "experiment drop --mpi-ranks 4", "mpi_ranks"),
    C("experiment-zero-ignored", "experiment drop --zero-ignored maybe", "zero_ignored"),
    C("experiment-material-traversal", "experiment drop --material ../../../../etc/passwd",
      "material"),
    C("experiment-material-unknown", "experiment drop --material wheat",
      "allowed: acrylic"),
    C("experiment-material-missing-file", "experiment drop --material {t}/bean.toml",
      "bean.toml: file not found"),
    C("experiment-material-folder", "experiment drop --material {s}/folder.toml",
      "is a folder"),
    C("experiment-material-zero", "experiment drop --material {s}/zero.toml",
      "not a regular file"),
    C("experiment-wall-is-particle", "experiment drop --wall-material soybean_sn29",
      "wall material"),
    C("experiment-material-bad-record", "experiment drop --material {t}/bean.toml",
      "density_kg_m3", bean__toml='name = "bean"\nkind = "particle"\n'
      'density_kg_m3 = inf\npoisson_ratio = 0.3\nyoungs_modulus_mpa = 100\n'
      '[particle]\ndiameter_mm = 7\n'),
    C("experiment-grain-spheres-zero", "experiment drop --grain-spheres 0", "grain_spheres"),
    C("experiment-grain-spheres-many", "experiment repose --grain-spheres 65",
      "grain_spheres"),
    C("experiment-template-negative-radius", "experiment drop --material {t}/bean.toml",
      "radius = -1 mm", bean__toml=BEAN + MEMBER.format(x=0, r=3) + MEMBER.format(x=1, r=-1)),
    C("experiment-template-apart", "experiment drop --material {t}/bean.toml",
      "touches no other member",
      bean__toml=BEAN + MEMBER.format(x=0, r=3) + MEMBER.format(x=9, r=3)),
    C("experiment-template-inside", "experiment drop --material {t}/bean.toml",
      "lies inside member 1",
      bean__toml=BEAN + MEMBER.format(x=0, r=3) + MEMBER.format(x=1, r=1)),
    C("experiment-template-thickness-over-length", "experiment drop --material {t}/bean.toml",
      "length >= width >= thickness", bean__toml=BEAN.replace(
          "thickness_mm = 6", "thickness_mm = 9") + "[particle.template]\nspheres = 4\n"),
    C("experiment-template-zero-axis", "experiment drop --material {t}/bean.toml",
      "width_mm", bean__toml=BEAN.replace("width_mm = 7", "width_mm = 0")
      + "[particle.template]\nspheres = 4\n"),
    C("experiment-template-member-fields", "experiment drop --material {t}/bean.toml",
      "needs exactly x_mm", bean__toml=BEAN + "[[particle.template.member]]\n"
      "x_mm = 0\ny_mm = 0\nradius_mm = 3\n"),
    C("experiment-template-missing-file", "experiment drop --material {t}/bean.toml",
      "grain.toml: file not found",
      bean__toml=BEAN + '[particle.template]\nfile = "grain.toml"\n'),
    C("experiment-template-both", "experiment drop --material {t}/bean.toml", "not both",
      bean__toml=BEAN + "[particle.template]\nspheres = 2\nmember = []\n"),
    C("experiment-grain-spheres-no-axes", "experiment drop --grain-spheres 4 --material "
      "{t}/bean.toml", "no length, width and thickness",
      bean__toml=BEAN.split("length_mm")[0]),
    C("properties-spheres-zero", "properties --spheres 0", "--spheres = 0"),
    C("experiment-calibrated-missing", "experiment drop --calibrated {t}/c.json",
      "c.json: file not found"),
    C("experiment-calibrated-binary", "experiment drop --calibrated {s}/binary.json",
      "binary.json"),
    C("experiment-calibrated-folder", "experiment drop --calibrated {s}/folder",
      "is a folder"),
    C("experiment-calibrated-zero", "experiment drop --calibrated {s}/zero.json",
      "not a regular file"),
    C("experiment-calibrated-list", "experiment drop --calibrated {s}/calibrated_list.json",
      "calibrated_list.json"),
    C("experiment-calibrated-empty-object", "experiment drop --calibrated {t}/c.json",
      "particle", c__json="{}"),
    # ------------------------------------------------------------- doe design
    C("design-unknown", "doe design cube --factor a=0:1", "design 'cube'"),
    C("design-no-factor", "doe design ccd", "--factor"),
    C("design-factor-no-range", "doe design ccd --factor B1", "expected NAME=LOW:HIGH"),
    C("design-factor-no-high", "doe design ccd --factor B1=0.5", "expected NAME=LOW:HIGH"),
    C("design-factor-reversed", "doe design ccd --factor B1=0.5:0.1 --factor B2=0:1",
      "high 0.1 must exceed low 0.5"),
    C("design-factor-equal", "doe design ccd --factor B1=0.5:0.5 --factor B2=0:1",
      "must exceed low"),
    C("design-factor-text", "doe design ccd --factor B1=a:b", "expected NAME=LOW:HIGH"),
    C("design-factor-inf", "doe design ccd --factor B1=0:inf --factor B2=0:1", "finite"),
    C("design-factor-nan", "doe design ccd --factor B1=nan:1 --factor B2=0:1", "finite"),
    C("design-factor-no-name", "doe design ccd --factor =0:1 --factor B2=0:1", "name"),
    C("design-factor-twice", "doe design ccd --factor a=0:1 --factor a=0:2", "'a'"),
    C("design-center-negative", "doe design ccd --factor a=0:1 --factor b=0:1 --center -1",
      "--center -1"),
    C("design-center-huge",
      "doe design ccd --factor a=0:1 --factor b=0:1 --center 1000000000", "--center"),
    C("design-alpha-0", "doe design ccd --factor a=0:1 --factor b=0:1 --alpha 0", "alpha"),
    C("design-alpha-negative", "doe design ccd --factor a=0:1 --factor b=0:1 --alpha -1",
      "alpha"),
    C("design-alpha-inf", "doe design ccd --factor a=0:1 --factor b=0:1 --alpha inf",
      "alpha"),
    C("design-alpha-nan", "doe design ccd --factor a=0:1 --factor b=0:1 --alpha nan",
      "alpha"),
    C("design-levels-1", "doe design ascent --factor a=0:1 --levels 1", "levels"),
    C("design-levels-huge", "doe design ascent --factor a=0:1 --levels 1000000000",
      "levels"),
    C("design-samples-0", "doe design lhs --factor a=0:1 --samples 0", "samples"),
    C("design-samples-huge", "doe design lhs --factor a=0:1 --samples 1000000000",
      "samples"),
    C("design-factorial-30", ["doe", "design", "factorial",
                              *(f"--factor=f{i}=0:1" for i in range(30))], "runs"),
    C("design-three-level-15", ["doe", "design", "three-level",
                                *(f"--factor=f{i}=0:1" for i in range(15))], "runs"),
    C("design-ccd-one-factor", "doe design ccd --factor a=0:1", "factor"),
    C("design-box-behnken-2", "doe design box-behnken --factor a=0:1 --factor b=0:1",
      "Box-Behnken: 2 factors: need >= 3"),
    C("design-generator-bad", ["doe", "design", "fractional", "--factor", "a=0:1", "--factor",
                               "b=0:1", "--factor", "c=0:1", "--generator", "a b z"],
      "generator"),
    C("design-augment-ccd", "doe design ccd --factor a=0:1 --factor b=0:1 --augment",
      "--augment"),
    C("design-seed-negative", "doe design ccd --factor a=0:1 --factor b=0:1 --seed -1",
      "--seed -1"),
    C("design-out-missing-folder",
      "doe design ccd --factor a=0:1 --factor b=0:1 --out {t}/no/d.csv",
      "folder does not exist"),
    C("design-out-folder", "doe design ccd --factor a=0:1 --factor b=0:1 --out {s}/folder",
      "--out"),
    C("design-out-read-only", "doe design ccd --factor a=0:1 --factor b=0:1 --out {ro}/d.csv",
      "cannot write"),
    # ------------------------------------------------------------- doe analyze
    C("analyze-missing", "doe analyze {t}/runs.csv --response y", "runs.csv: file not found"),
    C("analyze-folder", "doe analyze {s}/folder.csv --response y", "is a folder"),
    C("analyze-zero", "doe analyze {s}/zero.csv --response y", "not a regular file"),
    C("analyze-wide", "doe analyze {t}/w.csv --response c0",
      "300 columns; a table of runs has at most 256",
      w__csv=",".join(f"c{i}" for i in range(300)) + "\n" + ",".join(["1"] * 300) + "\n"),
    C("analyze-binary", "doe analyze {s}/binary.csv --response y", "binary.csv"),
    C("analyze-empty", "doe analyze {s}/empty.csv --response y", "header row"),
    C("analyze-header-only", "doe analyze {t}/r.csv --response y", "header row",
      r__csv="x,y\n"),
    C("analyze-ragged", "doe analyze {t}/r.csv --response y", "line 3",
      r__csv="x,y\n1,2\n3\n"),
    C("analyze-text-cell", "doe analyze {t}/r.csv --response y", "line 3, column 'y'",
      r__csv="x,y\n1,2\n2,abc\n3,4\n"),
    C("analyze-nan-cell", "doe analyze {t}/r.csv --response y", "line 3, column 'y'",
      r__csv="x,y\n1,2\n2,nan\n3,4\n"),
    C("analyze-inf-cell", "doe analyze {t}/r.csv --response y", "column 'x'",
      r__csv="x,y\n1,2\ninf,3\n3,4\n"),
    C("analyze-duplicate-header", "doe analyze {t}/r.csv --response y", "distinct",
      r__csv="x,x,y\n1,2,3\n"),
    C("analyze-no-response", "doe analyze {t}/r.csv --response z", "no column 'z'",
      r__csv=GOOD_DESIGN),
    C("analyze-no-block", "doe analyze {t}/r.csv --response y --block b", "no column 'b'",
      r__csv=GOOD_DESIGN),
    C("analyze-model", "doe analyze {t}/r.csv --response y --model cubic", "cubic",
      r__csv=GOOD_DESIGN),
    C("analyze-factor-missing", "doe analyze {t}/r.csv --response y --factor q=0:1",
      "no column 'q'", r__csv=GOOD_DESIGN),
    C("analyze-factor-reversed", "doe analyze {t}/r.csv --response y --factor x=3:0",
      "must exceed low", r__csv=GOOD_DESIGN),
    C("analyze-constant", "doe analyze {t}/r.csv --response y --model linear",
      "all 6 values equal", r__csv="x,y\n" + "".join(f"{i},5\n" for i in range(6))),
    C("analyze-too-few", "doe analyze {t}/r.csv --response y",
      "6 coefficients need more than 4 runs",
      r__csv="x,z,y\n0,0,1\n1,0,2\n0,1,3\n1,1,5\n"),
    C("analyze-lack-of-fit", "doe analyze {t}/r.csv --response y --model linear "
      "--lack-of-fit", "lack of fit", r__csv="x,y\n0,1\n1,2\n2,2\n3,5\n4,1\n5,3\n"),
    C("analyze-block-text", "doe analyze {t}/r.csv --response y", "--block",
      r__csv="x,b,y\n0,B1,1\n1,B1,2\n2,B2,3\n"),
    # ------------------------------------------------------------- calibrate: CLI
    C("calibrate-missing", "calibrate {t}/c.toml --out {t}/o", "c.toml: file not found"),
    C("calibrate-folder", "calibrate {s}/folder.toml --out {t}/o", "is a folder"),
    C("calibrate-zero", "calibrate {s}/zero.toml --out {t}/o", "not a regular file"),
    C("calibrate-binary", "calibrate {s}/binary.toml --out {t}/o", "binary.toml: not UTF-8"),
    C("calibrate-workers-0", "calibrate --workers 0 --out {t}/o", "--workers 0"),
    C("calibrate-workers-negative", "calibrate --workers -1 --out {t}/o", "--workers -1"),
    C("calibrate-workers-huge", "calibrate --workers 100000 --out {t}/o", "--workers"),
    C("calibrate-executor", "calibrate --executor gpu --out {t}/o", "executor 'gpu'"),
    C("calibrate-method", "calibrate --method best --out {t}/o",
      "--method 'best': allowed replicated, paper, bayes"),
    C("calibrate-engine", "calibrate --engine fluent --out {t}/o", "engine"),
    C("calibrate-mpi-ranks-0", "calibrate --engine liggghts --mpi-ranks 0 --out {t}/o",
      "mpi_ranks"),
    C("calibrate-out-file", "calibrate --out {s}/a_file", "--out"),
    C("calibrate-out-read-only", "calibrate --out {ro}/calibration", "cannot write"),
    C("calibrate-out-under-file", "calibrate --out {s}/a_file/o", "not a folder"),
    C("calibrate-init-missing-folder", "calibrate --init {t}/no/c.toml",
      "folder does not exist"),
    C("calibrate-init-exists", "calibrate --init {s}/a_file", "exists"),
    C("calibrate-init-folder", "calibrate --init {s}/folder", "exists"),
    C("calibrate-init-read-only", "calibrate --init {ro}/c.toml", "cannot write"),
    C("calibrate-dask-timeout", "calibrate --executor dask --dask-timeout-s 0 --out {t}/o",
      "--dask-timeout-s"),
    # ------------------------------------------------------------- calibrate: the config
    C("config-toml-syntax", "calibrate {t}/c.toml --out {t}/o", "not valid TOML",
      c__toml="seed = = 1\n"),
    C("config-unknown-field", "calibrate {t}/c.toml --out {t}/o", "sed: unknown field",
      c__toml="sed = 1\n"),
    C("config-seed-negative", "calibrate {t}/c.toml --out {t}/o", "seed = -1",
      c__toml="seed = -1\n"),
    C("config-seed-text", "calibrate {t}/c.toml --out {t}/o", "seed",
      c__toml='seed = "one"\n'),
    C("config-sweep-reversed", "calibrate {t}/c.toml --out {t}/o", "wall.restitution",
      c__toml="[wall]\nrestitution = {start = 0.6, stop = 0.4, step = 0.05}\n"),
    C("config-sweep-step-0", "calibrate {t}/c.toml --out {t}/o", "step",
      c__toml="[wall]\nrestitution = {start = 0.4, stop = 0.6, step = 0}\n"),
    C("config-sweep-step-tiny", "calibrate {t}/c.toml --out {t}/o", "levels",
      c__toml="[wall]\nrestitution = {start = 0.4, stop = 0.6, step = 1e-300}\n"),
    C("config-sweep-stop-inf", "calibrate {t}/c.toml --out {t}/o", "stop",
      c__toml="[wall]\nstatic_friction = {start = 0.4, stop = inf, step = 0.05}\n"),
    C("config-sweep-start-nan", "calibrate {t}/c.toml --out {t}/o", "start",
      c__toml="[wall]\nstatic_friction = {start = nan, stop = 0.6, step = 0.05}\n"),
    C("config-sweep-restitution-above-1", "calibrate {t}/c.toml --out {t}/o",
      "wall.restitution", c__toml="[wall]\nrestitution = {start = 1.2, stop = 1.5, "
      "step = 0.1}\n"),
    C("config-sweep-friction-negative", "calibrate {t}/c.toml --out {t}/o",
      "wall.rolling_friction", c__toml="[wall]\nrolling_friction = {start = -0.02, "
      "stop = 0.04, step = 0.01}\n"),
    C("config-sweep-replicates-0", "calibrate {t}/c.toml --out {t}/o", "replicates",
      c__toml="[wall]\nrestitution = {start = 0.4, stop = 0.6, step = 0.05, "
      "replicates = 0}\n"),
    C("config-sweep-replicates-huge", "calibrate {t}/c.toml --out {t}/o", "replicates",
      c__toml="[wall]\nrestitution = {start = 0.4, stop = 0.6, step = 0.05, "
      "replicates = 1000000000}\n"),
    C("config-sweep-three-levels", "calibrate {t}/c.toml --out {t}/o", "levels",
      c__toml="[wall]\nrestitution = {start = 0.4, stop = 0.6, step = 0.1}\n"),
    C("config-particle-reversed", "calibrate {t}/c.toml --out {t}/o",
      "particle.static_friction", c__toml="[particle]\nstatic_friction = [0.5, 0.2]\n"),
    C("config-particle-restitution-above-1", "calibrate {t}/c.toml --out {t}/o",
      "particle.restitution", c__toml="[particle]\nrestitution = [0.5, 1.5]\n"),
    C("config-particle-friction-negative", "calibrate {t}/c.toml --out {t}/o",
      "particle.rolling_friction", c__toml="[particle]\nrolling_friction = [-0.1, 0.2]\n"),
    C("config-particle-inf", "calibrate {t}/c.toml --out {t}/o", "particle.static_friction",
      c__toml="[particle]\nstatic_friction = [0.2, inf]\n"),
    C("config-particle-three-values", "calibrate {t}/c.toml --out {t}/o",
      "particle.restitution", c__toml="[particle]\nrestitution = [0.1, 0.2, 0.3]\n"),
    C("config-particle-levels", "calibrate {t}/c.toml --out {t}/o", "particle.levels",
      c__toml="[particle]\nlevels = 1\n"),
    C("config-particle-method", "calibrate {t}/c.toml --out {t}/o", "particle.method",
      c__toml='[particle]\nmethod = "best"\n'),
    C("config-bayes-response-unknown", "calibrate {t}/c.toml --out {t}/o",
      "particle.responses.0.name", c__toml='[particle]\nmethod = "bayes"\n'
      'responses = [{name = "weight"}]\n'),
    C("config-bayes-response-no-target", "calibrate {t}/c.toml --out {t}/o",
      "pile_height_mm: give its target (in mm)",
      c__toml='[particle]\nmethod = "bayes"\nresponses = [{name = "repose_angle_deg"}, '
      '{name = "pile_height_mm", tolerance = 1.0}]\n'),
    C("config-response-no-bench-target", "calibrate {t}/c.toml --out {t}/o",
      "no target for discharge_rate_kg_s", c__toml='[particle]\nresponses = [{name = '
      '"repose_angle_deg"}, {name = "discharge_rate_kg_s", tolerance = 0.002}]\n'),
    C("config-paper-responses", "calibrate {t}/c.toml --out {t}/o",
      "the paper method fits the repose angle alone", c__toml='[particle]\nmethod = '
      '"paper"\nresponses = [{name = "repose_angle_deg"}]\n'),
    C("config-bayes-tolerance-0", "calibrate {t}/c.toml --out {t}/o",
      "particle.responses.0.tolerance", c__toml='[particle]\nmethod = "bayes"\n'
      'responses = [{name = "repose_angle_deg", tolerance = 0}]\n'),
    C("config-bayes-initial-too-many", "calibrate {t}/c.toml --out {t}/o",
      "budget = 75: the Sobol start (initial = 70: 87 runs with its twins)",
      c__toml='[particle]\nmethod = "bayes"\ninitial = 70\n'),
    C("config-bayes-setting-on-replicated", "calibrate {t}/c.toml --out {t}/o",
      'initial: for method = "bayes" only', c__toml="[particle]\ninitial = 8\n"),
    C("config-particle-budget", "calibrate {t}/c.toml --out {t}/o", "budget = 10",
      c__toml="[particle]\nbudget = 10\n"),
    C("config-particle-tolerance-nan", "calibrate {t}/c.toml --out {t}/o",
      "particle.tolerance_deg", c__toml="[particle]\ntolerance_deg = nan\n"),
    C("config-target-inf", "calibrate {t}/c.toml --out {t}/o", "targets.rebound_height_mm",
      c__toml="[targets]\nrebound_height_mm = inf\n"),
    C("config-target-repose-90", "calibrate {t}/c.toml --out {t}/o",
      "targets.repose_angle_deg", c__toml="[targets]\nrepose_angle_deg = 95\n"),
    C("config-target-repose-nan", "calibrate {t}/c.toml --out {t}/o",
      "targets.repose_angle_deg", c__toml="[targets]\nrepose_angle_deg = nan\n"),
    C("config-target-std-alone", "calibrate {t}/c.toml --out {t}/o", "repose_angle_n",
      c__toml="[targets]\nrepose_angle_std_deg = 0.5\n"),
    C("config-photo-missing", "calibrate {t}/c.toml --out {t}/o", "front.png",
      c__toml='[targets]\nrepose_photos = ["{t}/front.png"]\n'),
    C("config-photo-folder", "calibrate {t}/c.toml --out {t}/o", "is a folder",
      c__toml='[targets]\nrepose_photos = ["{s}/folder.png"]\n'),
    C("config-photo-bomb", "calibrate {t}/c.toml --out {t}/o", "megapixels",
      c__toml='[targets]\nrepose_photos = ["{s}/bomb.png"]\n'),
    C("config-lift-speed-0", "calibrate {t}/c.toml --out {t}/o", "lift_speed_m_s",
      c__toml="[experiments]\nrepose = {lift_speed_m_s = 0}\n"),
    C("config-bench-lift-speed-0", "calibrate {t}/c.toml --out {t}/o",
      "repose_lift_speed_m_s", c__toml="[targets]\nrepose_lift_speed_m_s = 0\n"),
    C("config-lift-speeds-disagree", "calibrate {t}/c.toml --out {t}/o",
      "targets.repose_lift_speed_m_s = 0.005",
      c__toml="[targets]\nrepose_lift_speed_m_s = 0.005\n[experiments]\n"
              "repose = {lift_speed_m_s = 0.01}\n"),
    C("config-lift-speed-piles-negative", "calibrate {t}/c.toml --out {t}/o",
      "lift_speed_piles", c__toml="[particle]\nlift_speed_piles = -1\n"),
    C("config-angle-method-unknown", "calibrate {t}/c.toml --out {t}/o", "angle_method",
      c__toml='[particle]\nangle_method = "cone"\n'),
    C("config-experiment-unknown-field", "calibrate {t}/c.toml --out {t}/o", "colour",
      c__toml='[experiments]\ndrop = {colour = "red"}\n'),
    C("config-experiment-unknown", "calibrate {t}/c.toml --out {t}/o", "experiments",
      c__toml="[experiments]\nfly = {height = 1}\n"),
    C("config-experiment-size", "calibrate {t}/c.toml --out {t}/o", "particles",
      c__toml="[experiments]\nrepose = {diameter_mm = 1e-6}\n"),
    C("config-experiment-not-table", "calibrate {t}/c.toml --out {t}/o", "experiments",
      c__toml="[experiments]\nrepose = 3\n"),
    C("config-slide-settle-inf", "calibrate {t}/c.toml --out {t}/o", "settle_s",
      c__toml="[experiments]\nslide = {settle_s = inf}\n"),
    C("config-executor-kind", "calibrate {t}/c.toml --out {t}/o", "executor.kind",
      c__toml='[executor]\nkind = "gpu"\n'),
    C("config-executor-workers-0", "calibrate {t}/c.toml --out {t}/o", "executor.workers",
      c__toml="[executor]\nworkers = 0\n"),
    C("config-executor-timeout", "calibrate {t}/c.toml --out {t}/o", "executor.timeout_s",
      c__toml='[executor]\nkind = "dask"\ntimeout_s = -1\n'),
    C("config-material-traversal", "calibrate {t}/c.toml --out {t}/o",
      "../../../../etc/passwd", c__toml='material = "../../../../etc/passwd"\n'),
    C("config-material-unknown", "calibrate {t}/c.toml --out {t}/o", "allowed: acrylic",
      c__toml='material = "wheat"\n'),
    C("config-wall-unknown", "calibrate {t}/c.toml --out {t}/o", "wall_material",
      c__toml='wall_material = "steel"\n'),
    C("config-measurements-missing", "calibrate {t}/c.toml --out {t}/o", "m.toml",
      c__toml='measurements = "{t}/m.toml"\n'),
    C("config-measurements-zero", "calibrate {t}/c.toml --out {t}/o", "not a regular file",
      c__toml='measurements = "{s}/zero.toml"\n'),
    C("config-skip", "calibrate {t}/c.toml --out {t}/o", "skip",
      c__toml='skip = ["everything"]\n'),
    C("config-engine-mpi", "calibrate {t}/c.toml --out {t}/o", "mpi_ranks",
      c__toml="mpi_ranks = 4\n"),
    C("config-top-level-list", "calibrate {t}/c.toml --out {t}/o", "particle",
      c__toml="particle = [1, 2]\n"),
    # ------------------------------------------------------------- report, export
    C("report-missing", "report {t}/nope", "no results.json"),
    C("report-file", "report {s}/a_file", "not a folder"),
    C("report-empty-folder", "report {s}/folder", "no results.json"),
    C("report-results-list", "report {s}/results_list", "results.json"),
    C("report-results-object", "report {s}/results_object", "results.json"),
    C("report-results-config", "report {s}/results_config_only", "results.json"),
    C("report-results-binary", "report {s}/results_binary", "results.json"),
    C("report-results-zero", "report {s}/results_zero", "not a regular file"),
    C("report-read-only", "report {ro}", "no results.json"),
    C("export-missing", "export {t}/nope", "no results.json"),
    C("export-results-list", "export {s}/results_list", "results.json"),
    C("export-results-object", "export {s}/results_object", "results.json"),
    C("export-results-binary", "export {s}/results_binary", "results.json"),
    C("export-results-zero", "export {s}/results_zero", "not a regular file"),
    C("export-to", "export {s}/results_list --to abaqus", "--to 'abaqus'"),
    # ------------------------------------------------------------- status, runs
    C("status-missing", "status {t}/nope", "no runs.sqlite"),
    C("status-file", "status {s}/a_file", "not a folder"),
    C("status-garbage", "status {s}/store_garbage", "not a demcal run store"),
    C("status-folder", "status {s}/store_folder", "is a folder"),
    C("runs-missing", "runs {t}/nope", "no runs.sqlite"),
    C("runs-garbage", "runs {s}/store_garbage --csv", "not a demcal run store"),
    C("runs-folder", "runs {s}/store_folder", "is a folder"),
    C("report-store-garbage", "report {t}/o", "not a demcal run store"),
    # ------------------------------------------------------------- measure
    C("measure-missing", "measure {t}/nope.png", "nope.png: file not found"),
    C("measure-folder", "measure {s}/folder.png", "is a folder"),
    C("measure-binary", "measure {s}/binary.png", "binary.png"),
    C("measure-empty", "measure {s}/empty.png", "empty.png"),
    C("measure-zero", "measure {s}/zero.png", "not a regular file"),
    C("measure-bomb", "measure {s}/bomb.png", "megapixels"),
    C("measure-threshold-2", "measure {s}/bomb.png --threshold 2", "--threshold 2"),
    C("measure-threshold-nan", "measure {s}/bomb.png --threshold nan", "--threshold nan"),
    C("measure-pile", "measure {s}/bomb.png --pile grey", "--pile 'grey'"),
    C("measure-band-reversed", "measure {s}/bomb.png --band 0.8:0.2", "--band 0.8:0.2"),
    C("measure-band-text", "measure {s}/bomb.png --band low:high", "--band"),
    C("measure-band-nan", "measure {s}/bomb.png --band nan:0.5", "--band"),
    C("measure-horizontal", "measure {s}/bomb.png --horizontal 1,2,3", "--horizontal"),
    C("measure-horizontal-inf", "measure {s}/bomb.png --horizontal 0,0,inf,1",
      "--horizontal"),
    C("measure-horizontal-same", "measure {s}/bomb.png --horizontal 1,1,1,1",
      "--horizontal"),
    C("measure-scale-inf", "measure {s}/bomb.png --mm-per-px inf", "--mm-per-px inf"),
    C("measure-scale-0", "measure {s}/bomb.png --mm-per-px 0", "--mm-per-px 0"),
    C("measure-scale-nan", "measure {s}/bomb.png --mm-per-px nan", "--mm-per-px nan"),
    C("measure-plot-missing-folder", "measure {s}/bomb.png --plot {t}/no/p.png",
      "folder does not exist"),
    C("measure-plot-folder", "measure {s}/bomb.png --plot {s}/folder", "--plot"),
    C("measure-plot-read-only", "measure {s}/bomb.png --plot {ro}/p.png", "cannot write"),
    C("measure-plot-format", "measure {s}/bomb.png --plot {t}/out.xyz",
      "unknown figure format 'xyz'; allowed: "),
    C("measure-horizontal-vertical", "measure {s}/bomb.png --horizontal 10,10,10,200",
      "a line 90.0 degrees off level"),
    # ------------------------------------------------------------- engine warm-up
    C("warm-up-law", "engine warm-up --law spring", "rolling_model = 'spring'"),
    C("warm-up-kind", "engine warm-up --kind heap", "kind 'heap': allowed sphere"),
    C("warm-up-threads-0", "engine warm-up --threads 0", "--threads 0"),
    C("warm-up-threads-huge", "engine warm-up --threads 100000", "--threads 100000"),
    C("warm-up-threads-text", "engine warm-up --threads many", "--threads"),
]


def _fill(arg: str, t: Path, s: Path) -> str:
    return arg.replace("{t}", str(t)).replace("{s}", str(s)).replace("{ro}", READ_ONLY)


def test_the_corpus_covers_every_command_and_the_failure_classes():
    commands = {" ".join(c.args[:2]) if c.args[0] in ("doe", "engine") else c.args[0]
                for c in CASES}
    assert commands == {"properties", "experiment", "doe design", "doe analyze", "calibrate",
                        "report", "export", "status", "runs", "measure", "engine warm-up"}
    assert len(CASES) >= 150 and len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_refused_in_one_line_before_any_work(case, tmp_path, hostile, no_work):
    if not os.path.isdir(READ_ONLY) and "{ro}" in " ".join(case.args):
        pytest.skip(f"{READ_ONLY}: no such folder on this system")
    for name, text in case.files.items():
        (tmp_path / name).write_text(_fill(text, tmp_path, hostile))
    if case.id == "report-store-garbage":  # a finished-looking folder with a damaged store
        (tmp_path / "o").mkdir()
        from demcal.calibration.results import CampaignResult

        pair = {"restitution": 0.5, "static_friction": 0.5, "rolling_friction": 0.05}
        CampaignResult(complete=False, material="soybean_sn29", wall_material="acrylic",
                       targets={}, stages={}, executor="serial", config={},
                       particle_wall=pair, particle_particle=pair,
                       runs={"distinct": 0, "simulated": 0, "reused": 0, "wall_time_s": 0.0}
                       ).write(tmp_path / "o")
        (tmp_path / "o" / "runs.sqlite").write_bytes(b"\x00garbage" * 512)
    args = [_fill(a, tmp_path, hostile) for a in case.args]

    def too_slow(*_):
        raise WorkStarted("no answer within 60 s")

    old = signal.signal(signal.SIGALRM, too_slow)
    signal.alarm(60)
    try:
        result = runner.invoke(app, args)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    shown = f"exit {result.exit_code}\nstdout: {result.stdout}\nstderr: {result.stderr}"
    assert not isinstance(result.exception, WorkStarted), f"{result.exception}\n{shown}"
    assert result.exit_code == 2, shown
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), shown
    assert "Traceback" not in result.stdout + result.stderr, shown
    assert case.needle in lines[0], shown


def test_an_unreachable_dask_scheduler_is_one_line_within_its_timeout(tmp_path, monkeypatch):
    import time

    from demcal.calibration import campaign

    monkeypatch.setattr(campaign.Campaign, "run", lambda self: pytest.fail("the campaign ran"))
    # a port that takes the connection and never answers, as a stalled scheduler
    with socket.create_server(("127.0.0.1", 0)) as silent:
        port = silent.getsockname()[1]
        config = tmp_path / "c.toml"
        config.write_text(f'[executor]\nkind = "dask"\naddress = "tcp://127.0.0.1:{port}"\n')
        t0 = time.perf_counter()
        result = runner.invoke(app, ["calibrate", str(config), "--out", str(tmp_path / "o"),
                                     "--dask-timeout-s", "1"])
        elapsed = time.perf_counter() - t0
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: executor.address "
                                                   f"'tcp://127.0.0.1:{port}'"), lines
    assert "within 1 s" in lines[0] and "--dask-timeout-s" in lines[0]
    assert elapsed < 15, f"{elapsed:.0f} s: the timeout was not applied"  # default 30 s
    assert not (tmp_path / "o").exists()  # nothing made for a campaign that cannot start


def test_a_dask_address_that_refuses_the_connection_is_said_at_once(tmp_path, monkeypatch):
    """Nothing listens on the port: the connection is refused at once, so is the campaign,
    without waiting out the 30 s timeout."""
    import time

    from demcal.calibration import campaign

    monkeypatch.setattr(campaign.Campaign, "run", lambda self: pytest.fail("the campaign ran"))
    with socket.socket() as s:  # a free port, closed again: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    config = tmp_path / "c.toml"
    config.write_text(f'[executor]\nkind = "dask"\naddress = "tcp://127.0.0.1:{port}"\n')
    t0 = time.perf_counter()
    result = runner.invoke(app, ["calibrate", str(config), "--out", str(tmp_path / "o")])
    elapsed = time.perf_counter() - t0
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"127.0.0.1:{port} refused the connection" in lines[0], lines
    assert elapsed < 10, f"{elapsed:.0f} s: the client waited for its timeout"


def test_the_documented_limits_are_the_codes():
    """docs/limits.md states each limit; each row must hold the code's own value."""
    from demcal import files
    from demcal.calibration import config
    from demcal.cli import MAX_REPLICATES
    from demcal.doe import designs
    from demcal.experiments import base
    from demcal.imaging import photo
    from demcal.io import tables

    rows = {row.split("|")[1].strip(): row for row in
            (Path(__file__).parents[2] / "docs" / "limits.md").read_text().splitlines()
            if row.startswith("| ")}
    expected = {
        "a config, measurement, CSV or JSON file": f"at most {files.TEXT_LIMIT // 2**20} MiB",
        "a photo": f"at most {files.PHOTO_LIMIT // 2**20} MiB, at most "
                   f"{photo.MAX_MEGAPIXELS} megapixels",
        "particles": f"{base.MAX_PARTICLES:,}, and at most half the machine's memory at "
                     f"{base.BYTES_PER_PARTICLE} bytes",
        "steps": f"{base.MAX_STEPS:.0e}",
        "replicates of `demcal experiment`": f"1 to {MAX_REPLICATES}",
        "runs of a design (`doe design`, any kind)": f"{designs.MAX_RUNS:,}",
        "centre points": f"0 to {designs.MAX_CENTER}",
        "steepest-ascent levels, Latin-hypercube samples": f"2 to {designs.MAX_RUNS:,}",
        "levels of a wall sweep": f"to {config.MAX_SWEEP_LEVELS}",
        "worker processes": f"1 to {config.MAX_WORKERS}",
        "Dask scheduler": f"default {config.ExecutorConfig().timeout_s:g} s",
        "a table of runs (`doe analyze`, `Design.from_csv`)":
            f"at most {tables.MAX_COLUMNS} columns",
        "`--horizontal` (a photo's horizon)": f"within {photo.MAX_ROLL_DEG:g} degrees of level",
    }
    assert base.MEMORY_FRACTION == 0.5  # "half the machine's memory"
    for quantity, value in expected.items():
        assert quantity in rows, f"docs/limits.md has no row {quantity!r}"
        assert value in rows[quantity], f"docs/limits.md, {quantity}: expected {value!r}"
