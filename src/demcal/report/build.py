"""``build_report(out)``: OUT/report.html from a campaign folder, in the order a researcher
reads a calibration (the paper's tables and figures), with what is done so far when the
campaign is still running."""

from __future__ import annotations

import datetime
import html
from pathlib import Path

import numpy as np

import demcal
from demcal.calibration.config import RESPONSES
from demcal.calibration.results import ParticleStage, Pile
from demcal.doe.designs import Design, Factor
from demcal.errors import DemcalError
from demcal.experiments.angle import repose_angle
from demcal.experiments.base import PAPER_SYMBOLS
from demcal.files import check_output_file
from demcal.io.display import QUANTITIES
from demcal.materials.shapes import fitted
from demcal.report import figures
from demcal.report.data import CampaignData
from demcal.report.page import Page
from demcal.rsm.model import fit_response_surface

WALL = {  # stage -> (parameter, response label, paper figure)
    "wall_restitution": ("wall_restitution", "rebound height [mm]", "Fig 9a, Table 1"),
    "wall_static_friction": ("wall_static_friction", "slide angle [°]", "Fig 9b, Table 2"),
    "wall_rolling_friction": ("wall_rolling_friction", "roll angle [°]", "Fig 9c, Table 3"),
}
SYMBOL = {v: k for k, v in PAPER_SYMBOLS.items()}
LABEL = {"wall_restitution": "restitution, particle-wall",
         "wall_static_friction": "static friction, particle-wall",
         "wall_rolling_friction": "rolling friction, particle-wall",
         "restitution": "restitution, particle-particle",
         "static_friction": "static friction, particle-particle",
         "rolling_friction": "rolling friction, particle-particle"}


def build_report(out: str | Path) -> Path:
    """Write OUT/report.html (and OUT/figures/*.png|svg, OUT/tables/*.csv); its path."""
    data = CampaignData.load(out)
    check_output_file(data.out / "report.html", "report")  # before the figures are drawn
    name = data.properties.display_name or data.properties.name
    page = Page(data.out, f"DEM calibration of {name}")
    _header(page, data)
    _parameters(page, data)
    _claims(page, data)
    _material(page, data)
    for stage in WALL:
        _wall_stage(page, data, stage)
    particle = data.stage("particle") or ParticleStage()
    if particle.method == "bayes":
        _bayes(page, data, particle)
        _posterior(page, data, particle)
    else:
        _ascent(page, data, particle)
        surface, alpha = _ccd(page, data, particle)
        if surface is not None:
            _surfaces(page, data, particle, surface, alpha)
        _refinement(page, particle)
        _optimisation(page, particle)
        if surface is not None and particle.uncertainty is not None:
            _uncertainty(page, data, particle, surface, alpha)
    _bench_tests(page, data, particle)
    _verification(page, data)
    _pile(page, data)
    _run_statistics(page, data)
    return page.write(data.out / "report.html")


def _pending(page: Page, data: CampaignData, stages: list[str]) -> None:
    done = {name: (total, ok, bad) for name, total, ok, bad in data.stages}
    parts = [f"{s}: {done[s][1]} of {done[s][0]} runs done" + (f", {done[s][2]} failed"
                                                                 if done[s][2] else "")
             for s in stages if s in done]
    page.text("Not finished yet" + (f" ({'; '.join(parts)})" if parts else
                                    " (not started)") + ".", "pending")


def _header(page: Page, data: CampaignData) -> None:
    r, c = data.results, data.config
    rolling = c.experiments.get("repose", {}).get("rolling_model", "standard")
    status = ("complete" if data.complete else
              "<b>still running or stopped early</b>: this page shows the stages done so far; "
              "run <code>demcal report</code> again for more")
    page.text(f"Material <b>{html.escape(data.properties.name)}</b> on "
              f"<b>{html.escape(c.wall_material)}</b>; campaign {status}. "
              f"Generated {datetime.datetime.now().isoformat(timespec='seconds')} by demcal "
              f"{demcal.__version__} (engine of the runs: "
              f"{html.escape(str(r.engine_version))}); rolling-friction law <code>"
              f"{html.escape(rolling)}</code>; campaign seed {c.seed}.")
    src = data.properties.source
    if src is not None:
        page.text("Bench data: " + html.escape(src.citation or "") +
                  (f" doi:{html.escape(src.doi)}" if src.doi else ""))
    t = r.targets
    page.text("Bench targets: " + ", ".join(f"{html.escape(k)} = {v:.4g}" for k, v in t.items()
                                            if v is not None))


def _parameters(page: Page, data: CampaignData) -> None:
    page.heading("Calibrated parameter set", "parameters")
    r = data.results
    got = r.contact_parameters().model_dump()
    rows = []
    for name, label in LABEL.items():
        stage = name if name in WALL else "particle"  # each wall parameter is its own stage
        info = data.stage(stage)
        calibrated = info is not None and not info.skipped and (
            stage != "particle" or info.optimum is not None)
        ref = getattr(data.reference, name) if data.reference is not None else None
        value = got.get(name)
        diff = (100 * (value - ref) / ref if calibrated and ref else None)
        rows.append([SYMBOL[name], label, value if calibrated else None,
                     "calibrated" if calibrated else "not yet (start value)",
                     ref, diff])
    page.table("calibrated_parameters", ["symbol", "parameter", "demcal", "status",
                                         "paper / built-in record", "difference %"], rows)
    page.text("Symbols as in Chen et al. (2024): e, A2, A3 particle-wall (drop, slide, roll "
              "sweeps), B1, B2, B3 particle-particle (steepest ascent, CCD, optimisation to "
              "the repose angle); all six go into the exports (<code>demcal export</code>). "
              "Where demcal's values differ from the paper's, docs/validation.md says why "
              "(e.g. the paper's 59.93 mm rebound is e = 0.490 by its own Eq 7, not 0.474; "
              "B1-B3 are only as sharp as the 2-3° scatter of single simulated piles).")


def _claims(page: Page, data: CampaignData) -> None:
    """How well the calibrated set is known, and what it assumed, on the first screen."""
    particle = data.stage("particle")
    protocol = data.results.protocol
    if protocol:
        page.text(html.escape(protocol["lift_speed_note"])
                  + " The simulated angle moves by degrees per factor of 2 in lift speed "
                  "(docs/benchmarks.md): the set holds for a bench lifted at this speed.")
    u = None if particle is None else particle.uncertainty
    if u is None or u.total_ci95_deg is None:
        return
    lo, hi = u.ci95_deg
    text = (f"<b>The simulated mean angle at the set: {u.predicted_deg:.2f}° ± "
            f"{(hi - lo) / 2:.2f}°</b> (95 %, what the simulations pin); <b>with the bench "
            f"target's own uncertainty: ± {u.total_half_width_deg:.2f}°</b> (what the set "
            "may claim). ")
    if u.information_bound_deg is not None:
        text += (f"No estimate from these {u.piles} piles (one pile scatters by "
                 f"{u.scatter_deg:.2f}°) could state less than ± "
                 f"{u.information_bound_deg:.2f}°. ")
    page.text(text + html.escape(u.target_note))
    ident = particle.identifiability
    if ident is not None:
        page.text("<b>What the tests pin</b> (from " + html.escape(ident.source) + "): "
                  + " ".join(html.escape(s) for s in ident.sentences))
    lift = particle.lift_speed
    if lift is not None:
        parts = [f"at {s.factor:g}× ({s.lift_speed_m_s:g} m/s) the angle moves by "
                 f"{s.shift_deg:+.2f}° ({s.shift_ci95_deg[0]:+.2f} to "
                 f"{s.shift_ci95_deg[1]:+.2f}°) and B3 would be {s.rolling_friction:.4g}"
                 for s in lift.speeds]
        beyond = [s for s in lift.speeds if s.beyond_interval]
        lo_b3, hi_b3 = u.rolling_friction_interval
        page.text(("<b>The lift speed moves the calibrated B3 beyond its interval "
                   f"({lo_b3:.4g}-{hi_b3:.4g}):</b> " if beyond else
                   f"The lift speed moves B3 within its interval ({lo_b3:.4g}-{hi_b3:.4g}): ")
                  + "; ".join(parts) + f" ({lift.piles} piles at each speed, on the "
                  "verification's seeds).", "warning" if beyond else None)


def _material(page: Page, data: CampaignData) -> None:
    page.heading("Material properties", "material")
    rows = []
    for key, s in data.properties.quantities().items():
        d = QUANTITIES[key]
        rows.append([d.label, d.unit, s.mean * d.factor,
                     None if s.std is None else s.std * d.factor, s.minimum * d.factor,
                     s.maximum * d.factor, s.n, d.method])
    page.table("material_properties", ["quantity", "unit", "mean", "std", "min", "max", "n",
                                       "method"], rows)
    axes = data.measurements.axes
    if axes is not None and len(axes.length_mm) > 1:
        ell, w, t = (np.asarray(v, float) for v in (axes.length_mm, axes.width_mm,
                                                     axes.thickness_mm))
        sizes = {"length L": ell, "width W": w, "thickness T": t,
                 "equivalent diameter": np.cbrt(ell * w * t)}
        page.figure("size_histograms", figures.size_histograms(sizes),
                    "Measured axes and equivalent diameter (LWT)^1/3 with their normal fits "
                    "(the paper's Fig 2).")
    else:
        page.text("The bench data give means only (n = 1: the paper publishes no raw "
                  "repeats), so there are no size histograms; give raw axes per grain "
                  "(examples/measurements) to get them.", "note")
    _grain(page, data)


def _grain(page: Page, data: CampaignData) -> None:
    """The DEM grain the campaign simulated: its shape, its members, how sizes are drawn."""
    try:
        material = data.particle_material()
    except DemcalError:  # a record moved since the campaign: the report goes on without
        return
    p = material.particle
    grains = {"record": p.grain()}
    for name, cfg in data.config.experiments.items():
        if isinstance(cfg, dict) and cfg.get("grain_spheres"):
            grains[name] = (fitted(p.length, p.width, p.thickness, int(cfg["grain_spheres"]))
                            if None not in (p.length, p.width, p.thickness) else p.grain())
    words = [grain.words() if name == "record" else f"in the {name} test, {grain.words()}"
             for name, grain in grains.items()]
    fit = (" (Favier et al. 1999: a clump fitted to the measured ellipsoid's volume and "
           "principal moments)" if any(g.how == "axes" for g in grains.values()) else "")
    page.text(f"The DEM grain: {html.escape('; '.join(words))}{fit}; sizes: "
              f"{html.escape(p.sizes_words())}.")
    for name, grain in grains.items():
        if grain.size > 1:
            centers, radii, _ = grain.scaled(p.diameter)
            page.table(f"grain_members_{name}", ["member", "x mm", "y mm", "z mm",
                                                 "radius mm"],
                       [[k + 1, *(c * 1e3).tolist(), float(r) * 1e3] for k, (c, r) in
                        enumerate(zip(centers, radii, strict=True))])


def _wall_stage(page: Page, data: CampaignData, stage: str) -> None:
    name, response, paper = WALL[stage]
    page.heading(f"Particle-wall {LABEL[name].split(',')[0]} ({SYMBOL[name]}; {paper})", stage)
    info = data.stage(stage)
    if info is None:
        _pending(page, data, [stage, f"{stage}_verification"])
        return
    if info.skipped:
        page.text(f"Skipped by the config; {name} = {info.value:.4g} kept.", "note")
        return
    levels, reps = np.asarray(info.levels), np.asarray(info.replicates)
    page.figure(f"{stage}_curve", figures.calibration_curve(
        levels, reps, info.curve, info.target, info.value, name, response, info.r2),
        f"{name}: sweep, quadratic fit and its inverse at the bench value "
        f"{info.target:.4g}.")
    page.table(None, [name, *(f"run {i + 1}" for i in range(reps.shape[1])), "mean"],
               [[lv, *row, m] for lv, row, m in zip(levels, reps.tolist(), info.means,
                                                      strict=True)])
    page.text(f"Fit: <code>{html.escape(info.equation)}</code>, R² = {info.r2:.5f}, "
              f"adjusted R² = {info.r2_adj:.5f}. Inverse at {info.target:.4g}: "
              f"<b>{name} = {info.value:.4f}</b>. Verification runs at it: "
              + ", ".join(f"{v:.4g}" for v in info.verification)
              + f" (error of the mean {info.verification_error_percent:.2f} %).")


def _ascent(page: Page, data: CampaignData, particle: ParticleStage) -> None:
    page.heading("Steepest ascent (Table 4)", "ascent")
    a = particle.ascent
    if a is None:
        _pending(page, data, ["particle_ascent"])
        return
    target = data.results.targets["repose_angle_deg"]
    piles = a.piles_deg or [[ang] for ang in a.angles_deg]
    rows = [[i + 1, *lv, len(p), *(["no standing pile", ""] if ang is None else
                                   [ang, 100 * abs(ang - target) / target])]
            for i, (lv, ang, p) in enumerate(zip(a.levels, a.angles_deg, piles, strict=True))]
    page.table(None, ["level", "B1", "B2", "B3", "piles", "mean angle °",
                      "relative error %"], rows)
    page.figure("ascent", figures.ascent(a.angles_deg, target, a.best_level),
                f"Steepest-ascent path: level {a.best_level} is nearest the bench angle; "
                "its neighbours bound the CCD"
                + (" (the mean of the level's piles, every level on the same seeds)."
                   if len(piles[0]) > 1 else "."))
    if a.region_note:
        page.text(html.escape(a.region_note) + ".")


def _ccd(page: Page, data: CampaignData, particle: ParticleStage):
    page.heading("Central composite design (Table 6) and ANOVA (Table 7)", "ccd")
    ccd = particle.ccd
    if ccd is None:
        _pending(page, data, ["particle_ccd"])
        return None, None
    names = list(ccd.factors)
    factors = tuple(Factor(n, *ccd.factors[n]) for n in names)
    design = Design(ccd.kind, factors, np.asarray(ccd.coded))
    angles = np.asarray(ccd.angles_deg)
    rows = [[i + 1, *c, *x, y] for i, (c, x, y) in enumerate(zip(
        design.coded.tolist(), design.actual.tolist(), angles.tolist(), strict=True))]
    syms = [SYMBOL[n] for n in names]
    replicated = particle.method == "replicated"
    label = f"mean of {ccd.piles_per_point} piles °" if replicated else "angle °"
    page.table("particle_ccd_coded", ["std", *(f"{s} coded" for s in syms), *syms, label],
               rows)
    if replicated:
        surface = _surface_of_runs(factors, particle.runs)
        _excluded(page, particle)
    else:
        surface = fit_response_surface(design, angles)
    page.table(None, ["source", "sum of squares", "df", "mean square", "F", "p", ""],
               [[r.source, r.sum_sq, r.df, r.mean_sq, r.F, r.p, r.mark]
                for r in surface.anova.rows])
    fit = surface.anova.fit
    page.table("rsm_fit_statistics", ["std. dev.", "mean", "C.V. %", "R²", "adjusted R²",
                                      "predicted R²", "adequate precision", "PRESS"],
               [[fit["std_dev"], fit["mean"], fit["cv_percent"], fit["r2"], fit["r2_adj"],
                 fit["r2_pred"], fit["adeq_precision"], fit["press"]]])
    for note in surface.anova.notes:
        page.text(html.escape(note))
    if replicated:
        page.text("Model in actual units: <code>" + html.escape(surface.equation()) + "</code>, "
                  f"fitted on every standing pile ({len(surface.response)}: the CCD's "
                  f"{ccd.piles_per_point} piles a run and the refinement's), "
                  "so pure error is the scatter of true replicates and lack of fit is tested "
                  "against it. The CCD table shows each run's mean. p < 0.01 very "
                  "significant (**), < 0.05 significant (*).")
    else:
        page.text("Model in actual units: <code>" + html.escape(surface.equation()) + "</code>. "
                  "p < 0.01 very significant (**), < 0.05 significant (*). With a single "
                  "simulated pile per point the residual holds the pile-to-pile scatter of "
                  "2-3°; read the F values with that in mind.")
    return surface, float(np.abs(design.coded).max())


def _surface_of_runs(factors, runs: list[Pile]):
    """The replicated method's quadratic: every standing pile of the CCD and refinement."""
    from demcal.rsm.refine import fit_runs

    coded = np.array([[f.code(getattr(r, f.name)) for f in factors] for r in runs])
    response = np.array([np.nan if r.collapsed else r.angle_deg for r in runs])
    return fit_runs(factors, coded, response)


def _excluded(page: Page, particle: ParticleStage) -> None:
    out = particle.excluded
    if not out:
        page.text("No pile collapsed: every pile of the CCD and the refinement is in the fit.")
        return
    names = list(particle.ccd.factors)
    page.table("excluded_piles", ["stage", *(SYMBOL[n] for n in names), "pile", "angle °",
                                  "why left out"],
               [[r.stage, *(getattr(r, n) for n in names), r.replicate + 1, r.angle_deg,
                 r.reason] for r in out])
    page.text(f"{len(out)} pile(s) collapsed and are left out of the fit: a pile that runs "
              "out into a monolayer measures 0° in some direction, a cliff no quadratic "
              "follows.")


def _refinement(page: Page, particle: ParticleStage) -> None:
    ref = particle.refinement
    if ref is None:
        return
    page.heading("Refinement", "refinement")
    page.table("refinement_steps", ["refit", "piles in the fit", "predicted °",
                                    "95 % half-width °", "residual df"],
               [[i + 1, st.runs, st.predicted_deg, st.half_width_deg, st.df]
                for i, st in enumerate(ref.steps)])
    how = (f"It stopped when the 95 % interval of the predicted mean at the solution was "
           f"within ±{ref.tolerance_deg:g}° (±{ref.half_width_deg:.2f}°)."
           if ref.met else
           f"<b>It stopped on the simulation budget</b> ({ref.budget} simulations for the "
           f"particle stage) with the interval at ±{ref.half_width_deg:.2f}°, short of "
           f"the ±{ref.tolerance_deg:g}° asked: raise <code>[particle] budget</code> to "
           "narrow it.")
    page.text(f"After the CCD, {ref.added} piles were added in batches, each where it "
              "shrinks the variance of the fitted mean most at the solution and on the "
              "target contour beside it (the quadratic's variance is known before a pile is "
              "run), and the model was refitted after each batch. " + how)


def _uncertainty(page: Page, data: CampaignData, particle: ParticleStage, surface,
                 alpha: float) -> None:
    from demcal.rsm.refine import Target

    page.heading("How well the set is known", "uncertainty")
    u = particle.uncertainty
    t = u.target
    target = Target(t.value_deg, t.standard_error_deg, float("inf") if t.df is None else t.df)
    names = surface.names
    point = np.array([f.code(particle.optimum[f.name]) for f in surface.factors])
    j = names.index("rolling_friction")
    for a in (k for k in range(len(names)) if k != j):
        held = [n for k, n in enumerate(names) if k not in (a, j)]
        page.figure(f"target_contour_{names[a]}_{names[j]}",
                    figures.target_contour(surface, a, j, point, target, alpha),
                    f"Target contour ({target.value:.3g}°, solid) of the fitted mean over "
                    f"{names[a]} and {names[j]}, {', '.join(held)} held at the set (star); "
                    "shaded: the parameters whose predicted mean the data cannot tell from "
                    "the target at 95 % (fit and target uncertainty); grey: other angles.")
    lo, hi = u.rolling_friction_interval
    opens = u.rolling_friction_interval_open
    page.text(
        "With one response and three parameters the answer is a surface, not a point: the "
        "set reported is the point of the target contour nearest the design centre (coded "
        "units), the rule the paper used. "
        f"Predicted mean there: {u.predicted_deg:.2f}° (95 % interval "
        f"{u.ci95_deg[0]:.2f}-{u.ci95_deg[1]:.2f}°). Bench target {target.value:.3g}°"
        + (f" ± {t.standard_error_deg:.2f}° (standard error of its repeats)"
           if t.standard_error_deg else " (given as one value: no repeats, so taken as "
           "exact)")
        + f". With {SYMBOL['restitution']} and {SYMBOL['static_friction']} held, "
        f"<b>{SYMBOL['rolling_friction']} from {lo:.4g}"
        + (" (design bound)" if opens[0] else "") + f" to {hi:.4g}"
        + (" (design bound)" if opens[1] else "")
        + "</b> gives a predicted mean the data cannot tell from the target at 95 %.")


def _bayes(page: Page, data: CampaignData, particle: ParticleStage) -> None:
    page.heading("Bayesian calibration: the sequential design", "bayes")
    b, runs = particle.bayes, particle.runs
    names = [PAPER_SYMBOLS[s] for s in ("B1", "B2", "B3")]
    syms = [SYMBOL[n] for n in names]
    if b is None:
        _pending(page, data, ["particle_bayes"])
        if not runs:
            return
    ranges = [tuple(b.factors[n]) if b else (min(getattr(r, n) for r in runs),
                                             max(getattr(r, n) for r in runs)) for n in names]
    points = np.array([[getattr(r, n) for n in names] for r in runs])
    angles = np.array([r.angle_deg for r in runs])
    flat = np.array([r.collapsed for r in runs])
    chosen = ([particle.optimum[n] for n in names] if particle.optimum else points[-1])
    initial = b.initial if b else len(runs)
    page.figure("bayes_runs", figures.bayes_runs(points, angles, flat, initial, syms, ranges,
                                                 chosen, "repose angle [°]"),
                f"Every pile of the stage: the Sobol start ({initial} piles, squares), then "
                "the sequential batches (dots); crosses: piles that ran flat (no flank to "
                "measure: their neighbourhood is ruled out); star: the calibrated set. "
                "Each pile has its own seed.")
    if b is None:
        return
    tol = {r.name: r.tolerance for r in b.responses}
    page.table("bayes_steps", ["refit", "runs", *syms,
                               *(f"{r.name} predicted" for r in b.responses),
                               *(f"{r.name} 95 % half-width" for r in b.responses)],
               [[i + 1, st.runs, *(Factor(n, *b.factors[n]).decode(c) for n, c in
                                   zip(names, st.chosen_coded, strict=True)),
                 *st.predicted, *st.half_width] for i, st in enumerate(b.steps)])
    page.figure("bayes_convergence", figures.convergence(
        [st.runs for st in b.steps],
        {r.name: [st.half_width[k] for st in b.steps] for k, r in enumerate(b.responses)},
        tol), "The 95 % half-width of each response's predicted mean at the chosen point, "
                 "in units of its tolerance, after each refit.")
    how = ("It stopped when every response's 95 % interval at the chosen point was within "
           "its tolerance." if b.met else
           f"<b>It stopped on the simulation budget</b> ({b.budget} simulations for the "
           "particle stage, verification included) before every interval reached its "
           "tolerance: raise <code>[particle] budget</code> to narrow it.")
    page.text(
        f"{initial} piles of a scrambled Sobol design over the ranges, then batches of "
        f"{b.batch} (the workers), each pile placed by the {html.escape(b.criterion)}. A "
        "Gaussian process per response (Matérn 5/2, a length scale per parameter, and a "
        "white-noise term for the scatter between seeds, fitted by maximum likelihood) "
        "is refitted after each batch; the calibrated set is the point nearest the centre "
        "of the ranges (coded units) where every predicted mean meets its target. " + how)
    page.table("bayes_responses", ["response", "target", "target s.e.", "tolerance",
                                   "predicted at the set", "95 % interval",
                                   "noise sd (one run)", "length scales (coded)"],
               [[r.name, r.target, r.target_standard_error, r.tolerance, r.predicted,
                 f"{r.ci95[0]:.4g} to {r.ci95[1]:.4g}", r.surrogate["noise_std"],
                 ", ".join(f"{v:.3g}" for v in r.surrogate["length_scales_coded"])]
                for r in b.responses])


def _posterior(page: Page, data: CampaignData, particle: ParticleStage) -> None:
    page.heading("The posterior of B1, B2, B3", "posterior")
    post = data.results.posterior
    if post is None or particle.bayes is None:
        page.text("Not finished yet.", "pending")
        return
    names = list(post.mean)
    syms = [SYMBOL.get(n, n) for n in names]
    b = particle.bayes
    samples = data.posterior_samples()
    ranges = [tuple(b.factors[n]) for n in names]
    page.table("posterior", ["parameter", "mean", "std", "95 % interval", "calibrated set",
                             "share of the range"],
               [[s, post.mean[n], post.std[n], f"{post.ci95[n][0]:.4g} to "
                 f"{post.ci95[n][1]:.4g}", particle.optimum[n],
                 f"{100 * (post.ci95[n][1] - post.ci95[n][0]) / (r[1] - r[0]):.0f} %"]
                for s, n, r in zip(syms, names, ranges, strict=True)])
    if samples is not None:
        page.figure("posterior_corner", figures.posterior_corner(
            samples, syms, ranges, [particle.optimum[n] for n in names]),
            f"{post.draws} draws of the posterior: each parameter's marginal (diagonal) and "
            "each pair (below), over the search ranges; red: the calibrated set.")
        corr = np.corrcoef(samples.T)
        pairs = [(i, j) for i in range(len(names)) for j in range(i)]
        page.text("Posterior correlations: " + ", ".join(
            f"{syms[j]}-{syms[i]} {corr[i, j]:+.2f}" for i, j in pairs) + ".")
    identified = [s for s, n, r in zip(syms, names, ranges, strict=True)
                  if post.ci95[n][1] - post.ci95[n][0] < 0.5 * (r[1] - r[0])]
    free = len(names) - len(b.responses)
    words = {1: "one", 2: "two", 3: "three"}
    page.text(
        f"{html.escape(post.method[0].upper() + post.method[1:])}; "
        f"{post.effective_samples:.0f} effective samples. "
        + (f"With {words.get(len(b.responses), len(b.responses))} response"
           f"{'s' if len(b.responses) > 1 else ''} for {words[len(names)]} parameters the "
           f"targets pin a {'surface' if free == 2 else 'curve'}, not a point: the posterior "
           "is a ridge through the ranges, and the set reported is one point of it (the "
           "rule above). " if free in (1, 2) else "")
        + ("Parameters whose 95 % interval spans less than half their range: "
           + (", ".join(identified) if identified else "none") + "."))


def _surfaces(page: Page, data, particle: ParticleStage, surface, alpha: float) -> None:
    page.heading("Response surfaces", "surfaces")
    names = surface.names
    for a, b in figures.factor_pairs(len(names)):
        rest = [n for j, n in enumerate(names) if j not in (a, b)]
        page.figure(f"surface_{names[a]}_{names[b]}",
                    figures.response_surface(surface, a, b, alpha),
                    f"Repose angle over {names[a]} and {names[b]}"
                    + (f", {', '.join(rest)} at the centre" if rest else "") + ".")
    page.figure("predicted_vs_actual",
                figures.predicted_vs_actual(surface.response, surface.predict(surface.coded)),
                "Predicted against simulated angle, every design point.")


def _optimisation(page: Page, particle: ParticleStage) -> None:
    page.heading("Optimisation", "optimisation")
    sols = particle.solutions
    if not sols:
        page.text("Not finished yet.", "pending")
        return
    names = list(sols[0].actual)
    page.table("optimisation_solutions",
               ["rank", *(SYMBOL.get(n, n) for n in names), "predicted °", "desirability",
                "coded distance to centre"],
               [[i + 1, *(s.actual[n] for n in names), s.predicted_deg, s.desirability,
                 s.distance_to_centre] for i, s in enumerate(sols)])
    page.text("Desirability of the target angle (Derringer-Suich), multi-start over the "
              "design's coded box; ties go to the solution nearest the design centre "
              "(rank 1 is the calibrated set).")


def _bench_tests(page: Page, data: CampaignData, particle: ParticleStage) -> None:
    """The particle stage on several responses: each one's target, its predicted mean at
    the calibrated set and its fresh runs there."""
    if particle.method == "bayes" and particle.bayes is not None:
        fitted = {r.name: (r.target, r.target_standard_error, r.predicted, r.ci95)
                  for r in particle.bayes.responses}
    elif particle.responses is not None:
        fitted = {n: (r.target, r.target_standard_error, r.predicted, r.ci95)
                  for n, r in particle.responses.by_response.items()}
    else:
        return
    if len(fitted) < 2:
        return
    page.heading("Bench tests", "bench-tests")
    v = data.results.verification
    checked = (v.responses or {}) if v is not None else {}
    rows = []
    for name, (target, se, predicted, ci) in fitted.items():
        got = checked.get(name) or ({"mean_deg": v.mean_deg, "ci95_deg": v.ci95_deg}
                                    if v is not None and name == v.angle else None)
        rows.append([name, RESPONSES[name][0], target, se, predicted, f"{ci[0]:.4g}-{ci[1]:.4g}",
                     "" if got is None else got["mean_deg"],
                     "" if got is None else f"{got['ci95_deg'][0]:.4g}-{got['ci95_deg'][1]:.4g}"])
    page.table("bench_tests", ["response", "test", "bench target", "target s.e.",
                               "predicted at the set", "95 % interval", "verified mean",
                               "verified 95 % interval"], rows)
    joint = particle.responses
    text = (f"Every design point ran each of the tests {', '.join(particle.tests)} once, on "
            "seeds of its own; ")
    if joint is not None:
        text += ("a quadratic was fitted to each response and the set chosen where they "
                 "meet their targets jointly (Derringer-Suich desirability "
                 f"{joint.desirability:.3f}; 1 meets every target), refined by "
                 f"{joint.refinement.added} piles"
                 + ("." if joint.refinement.met else
                    ", <b>stopped on the budget before every interval reached its "
                    "tolerance</b>."))
    else:
        text += "the posterior's likelihood is the product over the responses."
    page.text(text)


def _verification(page: Page, data: CampaignData) -> None:
    page.heading("Verification (Table 8)", "verification")
    v = data.results.verification
    if v is None:
        _pending(page, data, ["particle_verification"])
        return
    target = v.target_deg
    rows = [[i + 1, a, 100 * abs(a - target) / target] for i, a in enumerate(v.replicates_deg)]
    page.table(None, ["replicate", "angle °", "relative error %"], rows)
    reps = v.replicates_deg
    if len(reps) < 2 or v.std_deg is None:
        page.text(f"Bench {target:.3g}°; model prediction {v.predicted_deg:.3f}°; simulated "
                  f"{v.mean_deg:.3f}° (one pile: no interval), relative error "
                  f"<b>{v.mean_relative_error_percent:.2f} %</b>.")
        return
    lo, hi = v.ci95_deg
    std = v.std_deg
    page.text(
        f"{len(reps)} fresh piles (seeds no design point used) at the calibrated set: mean "
        f"<b>{v.mean_deg:.2f}°</b>, 95 % interval <b>{lo:.2f}-{hi:.2f}°</b> (standard "
        f"deviation of one pile {std:.2f}°, standard error {v.standard_error_deg:.2f}°); "
        f"bench {target:.3g}° is " + ("inside" if v.target_in_ci else "<b>outside</b>")
        + f" the interval; model prediction {v.predicted_deg:.2f}°. Relative error of the "
        f"mean {v.relative_error_of_mean_percent:.2f} %.")
    page.text(
        "The paper's metric, the mean of the per-pile relative errors "
        f"({v.mean_relative_error_percent:.2f} % here), measures the scatter of one pile "
        "more than the calibration: with piles scattering by σ about a mean that is exactly "
        "on target it is σ √(2/π) / target, "
        f"{100 * std * (2 / np.pi) ** 0.5 / target:.1f} % at this σ of {std:.2f}° "
        f"(about 9 % at 2.5°), however good the set. The interval of the mean is the "
        "measure of the calibration.")


def _pile(page: Page, data: CampaignData) -> None:
    page.heading("A simulated pile", "pile")
    found = data.pile()
    if found is None:
        page.text("No stored pile yet (repose runs keep their final pile in "
                  "OUT/arrays/; runs from before that was kept have none).", "pending")
        return
    caption, arrays = found
    angle = repose_angle(arrays["position"], arrays["radius"])
    page.figure("pile", figures.pile(arrays["position"], arrays["radius"], angle),
                f"Final pile of {caption}: {len(arrays['radius'])} spheres; the red lines "
                "are the least-squares flank lines of the x, -x (upper left) and y, -y "
                "(lower left) slabs the angle is measured on.")
    page.table(None, ["direction", "angle °"], [[k, v] for k, v in angle.by_direction.items()])


def _run_statistics(page: Page, data: CampaignData) -> None:
    page.heading("Runs", "runs")
    r = data.results
    wall: dict[str, float] = {}
    for run in data.runs:
        wall[run.stage] = wall.get(run.stage, 0.0) + (run.wall_time_s or 0.0)
    rows = [[name, total, ok, bad, wall.get(name, 0.0)] for name, total, ok, bad in
            data.stages]
    page.table("run_statistics", ["stage", "planned", "succeeded", "failed",
                                  "simulation time s (sum over workers)"], rows)
    n = r.runs
    rests = (f"The results rest on {n.distinct} distinct simulations; the last invocation "
             if n.distinct is not None else "The last invocation ")
    page.text(rests + f"simulated {n.simulated} and reused {n.reused} from the store, in "
              f"{n.wall_time_s:.0f} s on the <code>{html.escape(r.executor)}</code> "
              "executor. Every run is in OUT/runs.sqlite (<code>demcal runs OUT --csv</code>).")
