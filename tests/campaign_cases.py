"""A tiny campaign shared by the campaign and report tests: the paper's whole chain on
small settings (a 40 mm cylinder, fast tilts, 4-level sweeps, a face-centred CCD)."""

from pathlib import Path

from demcal.calibration import Campaign, load_campaign, make_executor

TINY = """
seed = 1
{skip}
[wall]
restitution = {{start = 0.40, stop = 0.60, step = 0.0666666666667, replicates = 1}}
static_friction = {{start = 0.40, stop = 0.55, step = 0.05, replicates = 1}}
rolling_friction = {{start = 0.02, stop = 0.05, step = 0.01, replicates = 2}}
verification_replicates = 1
[targets]
repose_angle_deg = {target}
[particle]
static_friction = [0.30, 0.60]
rolling_friction = [0.05, 0.35]
levels = 5
ccd = "face"
center_points = 2
replicates = 1
budget = 30
batch = 4
verification_replicates = 2
[experiments]
slide = {{start_angle_deg = 18.0, tilt_rate_deg_s = 4.0}}
roll = {{tilt_rate_deg_s = 2.0}}
repose = {{cylinder_height_mm = 40.0, lift_speed_m_s = 0.05}}
"""
# Piles in a 40 mm cylinder stand 25-40 deg over these ranges and collapse below: the
# target sits inside that span, so the chain is tested, not whether tiny piles reach 22.5.
TINY_TARGET = 28.0
WALL_RUNS = 4 + 1 + 4 + 1 + 4 * 2 + 1  # sweeps and verifications of the wall stages
PARTICLE_BUDGET = 30
LIFT_RUNS = 2 * 2  # the verification's 2 seeds at half and at double the lift speed


def tiny_config(tmp_path, wall_only=True) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(skip='skip = ["particle"]' if wall_only else "",
                                target=TINY_TARGET))
    return path


def run_campaign(config_path, out, kind="serial", workers=None):
    cfg = load_campaign(config_path)
    pool = make_executor(kind, workers)
    try:
        return Campaign(cfg, out, pool).run()
    finally:
        pool.close()


