"""Figures of a run, after the paper's Figures 4-7.  Plots read results; they compute no kinematics.

Angles are drawn in degrees (deg, deg/s, deg/s^2) for readability; the CSV keeps rad.
Figures are plain :class:`matplotlib.figure.Figure` objects (no pyplot state, no
display needed); call ``fig.savefig(path)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .kinematics import ForwardResult

#: Above this many picks the legend is left out (the lines still are drawn).
LEGEND_MAX_PICKS = 8


def _pick_lines(ax, t, values: np.ndarray, names) -> None:
    for j, name in enumerate(names):
        ax.plot(t, values[:, j], lw=1, label=f"pick {name}")
    if 1 < len(names) <= LEGEND_MAX_PICKS:
        ax.legend(fontsize="small")


def _finish(fig: Figure, axes, title: str) -> Figure:
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.3)
    for ax in np.atleast_2d(axes)[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def figure_boom_cylinder(t: np.ndarray, res: ForwardResult, title: str = "") -> Figure:
    """Paper Figure 4: boom theta2, omega2, alpha2 (left) and lift cylinder theta4, omega4, alpha4 (right)."""
    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(3, 2, sharex=True)
    labels = [("theta", "deg"), ("omega", "deg/s"), ("alpha", "deg/s$^2$")]
    greek = {"theta": r"\theta", "omega": r"\omega", "alpha": r"\alpha"}
    for col, (k, part) in enumerate([("2", "boom (cutting arm)"), ("4", "lift cylinder")]):
        for row, (q, unit) in enumerate(labels):
            ax = axes[row, col]
            ax.plot(t, np.degrees(res[f"{q}{k}"]), lw=1.2, color="C0" if k == "2" else "C3")
            ax.set_ylabel(f"${greek[q]}_{k}$ ({unit})")
            if row == 0:
                ax.set_title(part)
    return _finish(fig, axes, title or "Boom and lift-cylinder motion (paper Fig. 4)")


def figure_pick_position_velocity(t: np.ndarray, res: ForwardResult, title: str = "") -> Figure:
    """Paper Figure 5: pick position x, y, z (mm) and velocity vx, vy, vz (mm/s), inertial frame."""
    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(3, 2, sharex=True)
    for row, c in enumerate("xyz"):
        _pick_lines(axes[row, 0], t, res[c], res.pick_names)
        axes[row, 0].set_ylabel(f"{c} (mm)")
        _pick_lines(axes[row, 1], t, res[f"v{c}"], res.pick_names)
        axes[row, 1].set_ylabel(f"$v_{c}$ (mm/s)")
    axes[0, 0].set_title("position")
    axes[0, 1].set_title("velocity")
    return _finish(fig, axes, title or "Pick position and velocity (paper Fig. 5)")


def figure_pick_acceleration(t: np.ndarray, res: ForwardResult, title: str = "") -> Figure:
    """Paper Figure 6: pick acceleration ax, ay, az (mm/s^2), inertial frame."""
    fig = Figure(figsize=(8, 8))
    axes = fig.subplots(3, 1, sharex=True)
    for row, c in enumerate("xyz"):
        _pick_lines(axes[row], t, res[f"a{c}"], res.pick_names)
        axes[row].set_ylabel(f"$a_{c}$ (mm/s$^2$)")
    return _finish(fig, axes[:, None], title or "Pick acceleration (paper Fig. 6)")


def figure_pick_path(t: np.ndarray, res: ForwardResult, title: str = "") -> Figure:
    """Paper Figure 7: the 3-D path of each pick tip (mm, inertial frame; y up)."""
    fig = Figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    x, y, z = res["x"], res["y"], res["z"]
    for j, name in enumerate(res.pick_names):
        # The inertial y axis is vertical: draw it as the plot's vertical axis.
        ax.plot(x[:, j], z[:, j], y[:, j], lw=0.8, label=f"pick {name}")
        ax.scatter(x[0, j], z[0, j], y[0, j], s=12, color="k")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_zlabel("y (mm, up)")
    if 1 < len(res.pick_names) <= LEGEND_MAX_PICKS:
        ax.legend(fontsize="small")
    ax.set_title(title or f"Pick path, t = {t[0]:g} to {t[-1]:g} s (dot: start) (paper Fig. 7)")
    fig.tight_layout()
    return fig


#: Output file name -> figure function, in the paper's order.
PAPER_FIGURES = {
    "fig4_boom_cylinder.png": figure_boom_cylinder,
    "fig5_pick_position_velocity.png": figure_pick_position_velocity,
    "fig6_pick_acceleration.png": figure_pick_acceleration,
    "fig7_pick_path.png": figure_pick_path,
}


def save_paper_figures(t: np.ndarray, res: ForwardResult, directory: str | Path, dpi: int = 120) -> list[Path]:
    """Draw Figures 4-7 of a run into ``directory`` (PNG); returns the paths written."""
    paths = []
    for name, draw in PAPER_FIGURES.items():
        fig = draw(t, res)
        path = Path(directory) / name
        fig.savefig(path, dpi=dpi)
        paths.append(path)
    return paths
