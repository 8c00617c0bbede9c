"""The report's figures, one function each; every function returns a matplotlib ``Figure``
(object-oriented API, no pyplot: no global state, no display needed)."""

from __future__ import annotations

import itertools

import numpy as np
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from scipy import stats

from demcal.experiments.angle import ReposeAngle
from demcal.rsm.model import ResponseSurface

LINE = "#c0392b"
POINT = "#1f4e79"


def size_histograms(sizes: dict[str, np.ndarray]) -> Figure:
    """Histograms of measured sizes [mm] (label -> values) with their normal fits (the
    paper's Fig 2): density-scaled bars, the normal pdf of the sample mean and std."""
    fig = Figure(figsize=(3.2 * len(sizes), 3.0), layout="constrained")
    for ax, (label, x) in zip(fig.subplots(1, len(sizes), squeeze=False)[0], sizes.items(),
                              strict=True):
        mean, std = float(np.mean(x)), float(np.std(x, ddof=1))
        ax.hist(x, bins="auto", density=True, color="#9ecae1", edgecolor=POINT)
        grid = np.linspace(x.min() - std, x.max() + std, 200)
        ax.plot(grid, stats.norm.pdf(grid, mean, std), color=LINE,
                label=f"N({mean:.2f}, {std:.2f}²)")
        ax.set(xlabel=f"{label} [mm]", ylabel="density [1/mm]", title=f"{label}, n = {x.size}")
        ax.legend(fontsize=8)
    return fig


def calibration_curve(levels, replicates, coefficients, target: float, found: float,
                      parameter: str, response: str, r2: float) -> Figure:
    """A particle-wall sweep (the paper's Fig 9): every run, the level means, the quadratic
    fit and its inverse at the bench value."""
    levels, replicates = np.asarray(levels), np.asarray(replicates)
    fig = Figure(figsize=(5.0, 3.6), layout="constrained")
    ax = fig.subplots()
    for r in range(replicates.shape[1]):
        ax.plot(levels, replicates[:, r], "o", color=POINT, alpha=0.35, ms=4,
                label="runs" if r == 0 else None)
    ax.plot(levels, replicates.mean(axis=1), "o", color=POINT, label="level means")
    grid = np.linspace(levels.min(), levels.max(), 200)
    ax.plot(grid, np.polyval(coefficients, grid), color=LINE, label=f"fit, R² = {r2:.4f}")
    ax.axhline(target, color="0.4", ls="--", lw=0.8)
    ax.axvline(found, color="0.4", ls="--", lw=0.8)
    ax.plot([found], [target], "*", color=LINE, ms=12,
            label=f"inverse: {parameter} = {found:.4f}")
    ax.set(xlabel=parameter, ylabel=response)
    ax.legend(fontsize=8)
    return fig


def ascent(angles, target: float, best_level: int) -> Figure:
    """The steepest-ascent path: angle and relative error per level (Table 4); a level
    without a standing pile (None) is a gap."""
    angles = np.asarray(angles, dtype=float)
    level = np.arange(1, angles.size + 1)
    fig = Figure(figsize=(5.0, 3.4), layout="constrained")
    ax = fig.subplots()
    ax.plot(level, angles, "o-", color=POINT, label="simulated angle")
    ax.axhline(target, color="0.4", ls="--", lw=0.8, label=f"bench {target:.2f}°")
    ax.set(xlabel="level", ylabel="repose angle [°]", xticks=level)
    err = ax.twinx()
    err.bar(level, 100 * np.abs(angles - target) / target, color=LINE, alpha=0.25, width=0.5)
    err.set_ylabel("relative error [%]", color=LINE)
    ax.plot([best_level], [angles[best_level - 1]], "*", color=LINE, ms=14,
            label=f"best: level {best_level}")
    ax.set_zorder(err.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax.legend(fontsize=8, loc="best")
    return fig


def response_surface(surface: ResponseSurface, a: int, b: int, alpha: float) -> Figure:
    """The fitted angle over factors a and b (actual units, coded -alpha..alpha), the others
    at their centre: a contour map and the surface."""
    fa, fb = surface.factors[a], surface.factors[b]
    ca, cb = np.meshgrid(np.linspace(-alpha, alpha, 41), np.linspace(-alpha, alpha, 41))
    coded = np.zeros((ca.size, len(surface.factors)))
    coded[:, a], coded[:, b] = ca.ravel(), cb.ravel()
    z = surface.predict(coded).reshape(ca.shape)
    xa, xb = fa.decode(ca), fb.decode(cb)
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax = fig.add_subplot(1, 2, 1)
    filled = ax.contourf(xa, xb, z, levels=14, cmap="viridis")
    lines = ax.contour(xa, xb, z, levels=7, colors="k", linewidths=0.5)
    ax.clabel(lines, fontsize=7, fmt="%.1f")
    fig.colorbar(filled, ax=ax, label="repose angle [°]")
    ax.set(xlabel=fa.name, ylabel=fb.name)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    ax3.plot_surface(xa, xb, z, cmap="viridis", linewidth=0, antialiased=True)
    ax3.set(xlabel=fa.name, ylabel=fb.name, zlabel="angle [°]")
    ax3.tick_params(labelsize=7)
    return fig


def target_contour(surface: ResponseSurface, a: int, b: int, point, target, alpha: float
                   ) -> Figure:
    """The target contour of the fitted mean over factors a and b (the others held at
    ``point``, coded), with its band: where |predicted mean - target| <= t * sqrt(se_fit^2
    + se_target^2) at 95 %, the set of parameters the data cannot tell from the target."""
    fa, fb = surface.factors[a], surface.factors[b]
    ca, cb = np.meshgrid(np.linspace(-alpha, alpha, 81), np.linspace(-alpha, alpha, 81))
    coded = np.repeat(np.asarray(point, dtype=float)[None, :], ca.size, axis=0)
    coded[:, a], coded[:, b] = ca.ravel(), cb.ravel()
    iv = surface.mean_interval(coded)
    se = np.sqrt(iv.standard_error ** 2 + target.standard_error ** 2)
    df = iv.df if target.standard_error == 0 else \
        se ** 4 / (iv.standard_error ** 4 / iv.df + target.standard_error ** 4 / target.df)
    band = (np.abs(iv.mean - target.value) / (stats.t.ppf(0.975, df) * se)).reshape(ca.shape)
    z = iv.mean.reshape(ca.shape)
    xa, xb = fa.decode(ca), fb.decode(cb)
    fig = Figure(figsize=(4.8, 3.9), layout="constrained")
    ax = fig.subplots()
    ax.contourf(xa, xb, band, levels=[0.0, 1.0], colors=[LINE], alpha=0.22)
    ax.contour(xa, xb, band, levels=[1.0], colors=[LINE], linewidths=0.6, linestyles=":")
    ax.contour(xa, xb, z, levels=[target.value], colors=[LINE], linewidths=1.6)
    lines = ax.contour(xa, xb, z, levels=7, colors="0.55", linewidths=0.5)
    ax.clabel(lines, fontsize=7, fmt="%.1f")
    ax.plot([fa.decode(point[a])], [fb.decode(point[b])], "*", color=POINT, ms=13)
    ax.set(xlabel=fa.name, ylabel=fb.name)
    return fig


def predicted_vs_actual(actual, predicted) -> Figure:
    actual, predicted = np.asarray(actual), np.asarray(predicted)
    fig = Figure(figsize=(4.2, 4.0), layout="constrained")
    ax = fig.subplots()
    lo, hi = min(actual.min(), predicted.min()), max(actual.max(), predicted.max())
    pad = 0.05 * (hi - lo or 1.0)
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.5", lw=0.8)
    ax.plot(actual, predicted, "o", color=POINT)
    ax.set(xlabel="simulated angle [°]", ylabel="model prediction [°]", aspect="equal",
           xlim=(lo - pad, hi + pad), ylim=(lo - pad, hi + pad))
    return fig


def pile(position, radius, angle: ReposeAngle, axis=(0.0, 0.0)) -> Figure:
    """A simulated pile seen from the side along y and along x, and from above; spheres as
    discs coloured by height, the fitted flank line of each direction drawn on the side
    views (the +x and -x flanks on the first, +y and -y on the second)."""
    pos = np.asarray(position) * 1e3
    rad = np.asarray(radius) * 1e3
    rel = pos[:, :2] - 1e3 * np.asarray(axis)
    fig = Figure(figsize=(12.0, 6.0), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.5, 1.0))
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[1, 0]),
            fig.add_subplot(grid[:, 1])]
    order = np.argsort(pos[:, 2])
    views = [("side, seen along y", rel[:, 0], pos[:, 2], ("x", "-x"), "x [mm]", "z [mm]"),
             ("side, seen along x", rel[:, 1], pos[:, 2], ("y", "-y"), "y [mm]", "z [mm]"),
             ("top", rel[:, 0], rel[:, 1], (), "x [mm]", "y [mm]")]
    # the side views show the pile and its near run-out, the top view everything
    near = float(np.percentile(np.abs(rel), 90)) + 4 * rad.max()
    far = float(np.abs(rel).max()) + rad.max()
    for ax, (title, u, v, flanks, xl, yl) in zip(axes, views, strict=True):
        discs = EllipseCollection(2 * rad[order], 2 * rad[order], 0.0, units="xy",
                                  offsets=np.column_stack([u[order], v[order]]),
                                  offset_transform=ax.transData, cmap="viridis",
                                  edgecolors="k", linewidths=0.2)
        discs.set_array(pos[order, 2])
        discs.set_clim(pos[:, 2].min(), pos[:, 2].max())
        ax.add_collection(discs)
        for name in flanks:
            line = angle.lines.get(name)
            if line is None:
                ax.text(0.08 if name.startswith("-") else 0.92, 0.9, f"{name}: no flank",
                        transform=ax.transAxes, color=LINE, ha="center", fontsize=9)
                continue
            centres, _, flank = angle.profiles[name]
            r = np.linspace(centres[flank].min(), centres[flank].max(), 2)
            sign = -1.0 if name.startswith("-") else 1.0
            z = (line[0] + line[1] * r) * 1e3
            ax.plot(sign * r * 1e3, z, color=LINE, lw=2.0)
            ax.annotate(f"{name}: {angle.by_direction[name]:.1f}°",
                        (sign * r.mean() * 1e3, z.mean()), xytext=(sign * 18, 16),
                        textcoords="offset points", color=LINE, fontsize=10, ha="center")
        ax.set(title=title, xlabel=xl, ylabel=yl, aspect="equal")
        if flanks:
            ax.set_xlim(-near, near)
            ax.set_ylim(0, (v.max() + rad.max()) * 1.5)
        else:
            ax.set_xlim(-far, far)
            ax.set_ylim(-far, far)
    fig.colorbar(axes[2].collections[0], ax=axes[2], label="height z [mm]", shrink=0.7)
    fig.suptitle(f"repose angle {angle.mean:.2f}° ± {angle.std:.2f}° (mean and std of the "
                 "x, y, -x, -y flanks)")
    return fig


def factor_pairs(k: int) -> list[tuple[int, int]]:
    return list(itertools.combinations(range(k), 2))


def posterior_corner(samples, names: list[str], ranges, chosen) -> Figure:
    """The posterior's draws (n, k) as a corner plot: each parameter's marginal (diagonal)
    and each pair's draws (below), over the search ranges; the chosen set as a star."""
    samples = np.asarray(samples)
    k = len(names)
    fig = Figure(figsize=(2.4 * k, 2.3 * k), layout="constrained")
    axes = fig.subplots(k, k, squeeze=False)
    for i in range(k):
        for j in range(k):
            ax = axes[i, j]
            if j > i:
                ax.set_axis_off()
                continue
            if i == j:
                ax.hist(samples[:, j], bins=30, range=ranges[j], density=True,
                        color="#9ecae1", edgecolor=POINT, lw=0.4)
                ax.axvline(chosen[j], color=LINE, lw=1.0)
                ax.set(xlim=ranges[j], yticks=[])
            else:
                ax.plot(samples[:, j], samples[:, i], ".", color=POINT, ms=1.5, alpha=0.25)
                ax.plot([chosen[j]], [chosen[i]], "*", color=LINE, ms=10)
                ax.set(xlim=ranges[j], ylim=ranges[i])
                if j == 0:
                    ax.set_ylabel(names[i])
            if i == k - 1:
                ax.set_xlabel(names[j])
    return fig


def bayes_runs(points, values, flat, initial: int, names: list[str], ranges, chosen,
               label: str) -> Figure:
    """The bayes method's runs over each pair of parameters, coloured by the response; the
    space-filling start as squares, the sequential runs as dots, flat piles as crosses."""
    points, values, flat = np.asarray(points), np.asarray(values), np.asarray(flat, bool)
    pairs = factor_pairs(len(names))
    fig = Figure(figsize=(3.6 * len(pairs), 3.3), layout="constrained")
    axes = fig.subplots(1, len(pairs), squeeze=False)[0]
    order = np.arange(len(points))
    standing = ~flat
    lo, hi = (np.nanmin(values[standing]), np.nanmax(values[standing])) if standing.any() \
        else (0.0, 1.0)
    for ax, (a, b) in zip(axes, pairs, strict=True):
        for mask, marker in ((standing & (order < initial), "s"),
                             (standing & (order >= initial), "o")):
            sc = ax.scatter(points[mask, a], points[mask, b], c=values[mask], marker=marker,
                            s=22, cmap="viridis", vmin=lo, vmax=hi, edgecolors="k",
                            linewidths=0.3)
        ax.plot(points[flat, a], points[flat, b], "x", color="0.4", ms=5)
        ax.plot([chosen[a]], [chosen[b]], "*", color=LINE, ms=12)
        ax.set(xlim=ranges[a], ylim=ranges[b], xlabel=names[a], ylabel=names[b])
    fig.colorbar(sc, ax=axes[-1], label=label, shrink=0.85)
    return fig


def convergence(runs, half_widths: dict[str, list[float]], tolerances: dict[str, float]
                ) -> Figure:
    """The 95 % half-width of each response's predicted mean at the chosen point after
    each refit, against the runs it rests on, with each tolerance (dashed)."""
    fig = Figure(figsize=(5.0, 3.4), layout="constrained")
    ax = fig.subplots()
    for name, half in half_widths.items():
        ax.plot(runs, np.asarray(half) / tolerances[name], "o-", ms=3, label=name)
    ax.axhline(1.0, color="0.4", ls="--", lw=0.8)
    ax.set(xlabel="runs in the fit", ylabel="half-width / tolerance", yscale="log")
    ax.legend(fontsize=8)
    return fig
