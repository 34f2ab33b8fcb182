"""Figures: the paper's time plots of a recovery (its figures 7 and 9)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import controllers  # noqa: E402

WHEEL_COLORS = ("tab:red", "tab:green", "tab:blue")


def _outcome_text(result) -> str:
    if result.fell:
        reason = {"tilt": "toppled", "ball_out": "ball left the wheels",
                  "policy_nan": "policy gave NaN"}.get(result.fall_reason, result.fall_reason)
        return f"fell at {result.fall_time_s:.2f} s ({reason})"
    return "recovered" if result.recovered else "did not settle"


def plot_recovery(result, path: str | Path, horizon: float | None = None,
                  wheel_azimuths=(90, 210, 330)) -> Path:
    """Tilt in both planes, the three motor speeds and torques against time.

    ``horizon`` limits the time axis (the paper shows the first 1.25 s).
    """
    traj = result.trajectory
    if traj is None:
        raise ValueError("this episode was run without logging")
    t = traj.time
    keep = t <= horizon + 1e-9 if horizon is not None else slice(None)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True)
    ax = axes[0]
    ax.plot(t[keep], np.degrees(traj.tilt_x[keep]), label=r"$\varphi_x$ (toward +x)")
    ax.plot(t[keep], np.degrees(traj.tilt_y[keep]), label=r"$\varphi_y$ (toward +y)")
    ax.plot(t[keep], np.degrees(traj.beta[keep]), "k:", lw=1, label=r"$\beta$")
    ax.axhline(0, color="0.6", lw=0.6)
    ax.set_ylabel("body angle [deg]")
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    for i in range(3):
        axes[1].plot(t[keep], traj.motor_speed[i][keep], color=WHEEL_COLORS[i],
                     label=f"motor {i + 1} ({wheel_azimuths[i]:g} deg)")
        axes[2].plot(t[keep], traj.motor_torque[i][keep], color=WHEEL_COLORS[i])
    axes[1].set_ylabel("wheel speed [rad/s]")
    axes[1].legend(loc="upper right", fontsize=8, ncol=3)
    axes[1].axhline(0, color="0.6", lw=0.6)
    axes[2].set_ylabel("wheel torque [N m]")
    axes[2].axhline(0, color="0.6", lw=0.6)
    axes[2].set_xlabel("time [s]")
    if result.fell and result.fall_time_s is not None:
        for a in axes:
            a.axvline(result.fall_time_s, color="k", ls="--", lw=0.8)
    fig.suptitle(
        f"{result.controller}: alpha {result.alpha_deg:g} deg, beta {result.beta_deg:g} deg"
        f" - {_outcome_text(result)}",
        fontsize=11,
    )
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# --- recovery-area maps -----------------------------------------------------------

RECOVERED_COLOR = "#fde725"  # the paper's yellow (viridis end)
FELL_COLOR = "#440154"  # the paper's purple (viridis start)


def _polar_axes(ax, beta_max: float, wheel_azimuths=(90.0, 210.0, 330.0)):
    ax.set_theta_zero_location("E")
    ax.set_theta_direction(1)
    ax.set_rlim(0, beta_max)
    ax.set_rlabel_position(15)
    for az in wheel_azimuths:
        ax.plot([np.radians(az)] * 2, [0, beta_max], color="0.25", lw=1.2, ls="--")
    ax.set_xticks(np.radians(np.arange(0, 360, 30)))
    ax.tick_params(labelsize=7)


def _scatter_map(ax, grid, recovered, beta_max, size):
    alphas, betas = np.meshgrid(np.radians(grid.alphas), grid.betas, indexing="ij")
    ax.scatter(alphas[~recovered], betas[~recovered], s=size, c=FELL_COLOR, lw=0,
               label="fell")
    ax.scatter(alphas[recovered], betas[recovered], s=size, c=RECOVERED_COLOR, lw=0,
               edgecolors="0.4", label="recovered")


def _marker_size(grid) -> float:
    n = len(grid.alphas) * len(grid.betas)
    return float(np.clip(6000.0 / max(n, 1), 4.0, 60.0))


def plot_recovery_map(result, path, title: str | None = None) -> Path:
    """The paper's polar figure: radius beta, angle alpha, wheels dashed."""
    grid = result.grid
    summary = result.summary()
    fig = plt.figure(figsize=(6.2, 6.4))
    ax = fig.add_subplot(projection="polar")
    beta_max = grid.beta_max + grid.beta_step / 2
    _polar_axes(ax, beta_max)
    _scatter_map(ax, grid, result.recovered_grid(), beta_max, _marker_size(grid))
    ax.legend(loc="lower left", bbox_to_anchor=(-0.12, -0.12), fontsize=8, frameon=False)
    ax.set_title(title or (
        f"{result.spec.controller}: recovered {summary['recovered_fraction']:.0%} of cells, "
        f"{summary['recovered_area_deg2']:.0f} deg$^2$\n(radius beta, angle alpha, "
        "dashed: wheel directions)"), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_comparison(lqr, compound, path) -> Path:
    """Two maps side by side (the LQR's and the compound controller's, or any
    two on one grid), and the cells only one recovers."""
    grid = lqr.grid
    a, b = lqr.recovered_grid(), compound.recovered_grid()
    beta_max = grid.beta_max + grid.beta_step / 2
    size = _marker_size(grid) * 0.8
    fig = plt.figure(figsize=(15, 5.6))
    for k, (result, rec) in enumerate(((lqr, a), (compound, b))):
        ax = fig.add_subplot(1, 3, k + 1, projection="polar")
        _polar_axes(ax, beta_max)
        _scatter_map(ax, grid, rec, beta_max, size)
        s = result.summary()
        ax.set_title(f"{result.spec.controller}: {s['recovered_fraction']:.0%} of cells, "
                     f"{s['recovered_area_deg2']:.0f} deg$^2$", fontsize=10)
    ax = fig.add_subplot(1, 3, 3, projection="polar")
    _polar_axes(ax, beta_max)
    alphas, betas = np.meshgrid(np.radians(grid.alphas), grid.betas, indexing="ij")
    both = a & b
    only_c, only_l = b & ~a, a & ~b
    ax.scatter(alphas[both], betas[both], s=size, c="0.85", lw=0, label="both recover")
    name_l, name_c = lqr.spec.controller, compound.spec.controller
    name_l, name_c = controllers.label(name_l), controllers.label(name_c)
    ax.scatter(alphas[only_c], betas[only_c], s=size * 1.4, c="tab:green", lw=0,
               label=f"only {name_c} ({only_c.sum()})")
    ax.scatter(alphas[only_l], betas[only_l], s=size * 1.4, c="tab:red", lw=0,
               label=f"only {name_l} ({only_l.sum()})")
    ax.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.15), fontsize=8, frameon=False)
    area_l = lqr.summary()["recovered_area_deg2"]
    area_c = compound.summary()["recovered_area_deg2"]
    ratio = area_c / area_l if area_l > 0 else float("inf")
    ax.set_title(f"difference (area ratio {name_c}/{name_l} {ratio:.2f})", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_time_figures(results, path, horizon: float = 1.25) -> Path:
    """The paper's figures 7 and 9 side by side: one column per controller."""
    fig, axes = plt.subplots(2, len(results), figsize=(6.2 * len(results), 6.0),
                             sharex=True, squeeze=False)
    for col, result in enumerate(results):
        traj = result.trajectory
        keep = traj.time <= horizon + 1e-9
        t = traj.time[keep]
        ax = axes[0, col]
        ax.plot(t, np.degrees(traj.tilt_x[keep]), label=r"$\varphi_x$")
        ax.plot(t, np.degrees(traj.tilt_y[keep]), label=r"$\varphi_y$")
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylabel("body angle [deg]")
        ax.legend(fontsize=8, loc="upper right")
        ax.set_title(f"{result.controller}: alpha {result.alpha_deg:g}, beta "
                     f"{result.beta_deg:g} deg - {_outcome_text(result)}", fontsize=10)
        ax = axes[1, col]
        for i in range(3):
            ax.plot(t, traj.motor_speed[i][keep], color=WHEEL_COLORS[i],
                    label=f"motor {i + 1}")
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylabel("motor speed at the wheel [rad/s]")
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=8, loc="upper right", ncol=3)
        if result.fell and result.fall_time_s is not None and result.fall_time_s <= horizon:
            for a in axes[:, col]:
                a.axvline(result.fall_time_s, color="k", ls="--", lw=0.8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_bound(rows, maps, path) -> Path:
    """The physical limit (``bound`` rows: alpha_deg, beta_bound_deg) as a
    closed curve over each recovery map in ``maps`` (or alone)."""
    alphas = np.radians([r["alpha_deg"] for r in rows] + [rows[0]["alpha_deg"] + 360.0])
    bounds = [r["beta_bound_deg"] for r in rows] + [rows[0]["beta_bound_deg"]]
    beta_max = max([max(bounds) + 2.0] + [m.grid.beta_max + m.grid.beta_step / 2 for m in maps])
    panels = maps or [None]
    fig = plt.figure(figsize=(5.2 * len(panels), 5.6))
    for k, result in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="polar")
        _polar_axes(ax, beta_max)
        title = "the physical limit of recovery"
        if result is not None:
            _scatter_map(ax, result.grid, result.recovered_grid(), beta_max,
                         _marker_size(result.grid) * 0.8)
            s = result.summary()
            area = bound_area_deg2(rows, result.grid)
            title = (f"{result.spec.controller}: {s['recovered_area_deg2']:.0f} deg$^2$, "
                     f"{s['recovered_area_deg2'] / area:.0%} of the bound's {area:.0f}")
        ax.plot(alphas, bounds, color="tab:blue", lw=2.0, label="bound (trajectory opt.)")
        ax.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.15), fontsize=8, frameon=False)
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def bound_area_deg2(rows, grid=None) -> float:
    """The area (deg^2, beta as the radius) inside the bound's curve: on a
    map's ``grid``, the cells at or below the bound in their direction,
    counted as the maps count theirs (delta alpha * beta * delta beta); without
    one, the curve piecewise constant over each direction's share."""
    if grid is None:
        n = len(rows)
        return float(sum(0.5 * (2 * np.pi / n) * r["beta_bound_deg"] ** 2 for r in rows))
    bound = {r["alpha_deg"]: r["beta_bound_deg"] for r in rows}
    d_alpha = np.radians(grid.alpha_step)
    return float(sum(d_alpha * b * grid.beta_step for a in grid.alphas for b in grid.betas
                     if b <= bound.get(a, 0.0) + 1e-9))


def plot_robustness(rows, path) -> Path:
    """Recovered fraction against each perturbation, one line per controller."""
    names = list(dict.fromkeys(r["perturbation"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    cols = min(5, len(names))
    nrows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(nrows, cols, figsize=(3.2 * cols, 2.8 * nrows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        for c in controllers:
            pts = sorted((r["value"], r["recovered_fraction"]) for r in rows
                         if r["perturbation"] == name and r["controller"] == c)
            if pts:
                x, y = zip(*pts)
                ax.plot(x, y, marker="o", ms=3, label=c)
        unit = next(r["unit"] for r in rows if r["perturbation"] == name)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel(unit, fontsize=8)
        ax.set_ylim(-0.05, 1.05)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    axes.flat[0].set_ylabel("recovered fraction", fontsize=8)
    axes.flat[0].legend(fontsize=7, frameon=False)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
