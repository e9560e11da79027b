"""Figures of a cutting run: torque and power against time, depth and force against the head angle, the
lacing's load balance, and the rock face after the run.

Plots read what :mod:`roadheader.cutting.loads` computed; they compute no kinematics and no loads.  Angles are
drawn in degrees, torques in kN m, powers in kW, depths in mm, forces in kN.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .face import face_axes
from .plots import save_figure

#: Angle bins of the depth and force envelopes, deg.
ENVELOPE_BIN = 2.0


@dataclass
class LoadsSample:
    """The states of a run drawn in the figures (every k-th): times ``t`` ``(m,)`` s, ``T3_cut`` N m, ``P_cut``
    kW, ``n_cutting``, ``V`` m^3 ``(m,)``; per pick ``angle`` rad, ``depth`` mm, ``Fc`` N ``(m, p)``;
    ``decimated``: fewer than all the states."""

    t: np.ndarray
    T3_cut: np.ndarray
    P_cut: np.ndarray
    n_cutting: np.ndarray
    V: np.ndarray
    angle: np.ndarray
    depth: np.ndarray
    Fc: np.ndarray
    decimated: bool


def _grid(axes) -> None:
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.3)


def figure_torque_power(s: LoadsSample, title: str = "") -> Figure:
    """The head's cutting torque, the power the rock absorbs, and the rock removed and picks in rock, against t."""
    fig = Figure(figsize=(10, 8))
    ax = fig.subplots(3, 1, sharex=True)
    ax[0].plot(s.t, s.T3_cut / 1e3, lw=0.8, color="C0")
    ax[0].set_ylabel("T3_cut (kN m)")
    ax[1].plot(s.t, s.P_cut, lw=0.8, color="C3")
    ax[1].set_ylabel("P_cut (kW)")
    ax[2].plot(s.t, s.V, lw=1.2, color="C2")
    ax[2].set_ylabel("V removed (m$^3$)")
    twin = ax[2].twinx()
    twin.plot(s.t, s.n_cutting, lw=0.6, color="0.5")
    twin.set_ylabel("picks in rock", color="0.4")
    ax[2].set_xlabel("t (s)")
    _grid(ax)
    fig.suptitle(title or "cutting torque and power")
    fig.tight_layout()
    return fig


def _envelope(angle_deg: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The largest value in each ENVELOPE_BIN of angle (bins with none are left out)."""
    edges = np.arange(-180.0, 180.0 + ENVELOPE_BIN, ENVELOPE_BIN)
    k = np.clip(np.digitize(angle_deg, edges) - 1, 0, edges.size - 2)
    top = np.full(edges.size - 1, -np.inf)
    np.maximum.at(top, k, values)
    keep = np.isfinite(top) & (top > 0)
    return 0.5 * (edges[:-1] + edges[1:])[keep], top[keep]


def figure_depth_force(s: LoadsSample, title: str = "") -> Figure:
    """Every pick's depth of cut and cutting force against its place in the head's turn (the angle from the
    face normal about the head axis): the sampled (state, pick) points in rock and their envelope."""
    fig = Figure(figsize=(10, 7))
    ax = fig.subplots(2, 1, sharex=True)
    cut = s.depth > 0
    a = np.degrees(s.angle[cut])
    for row, (values, label) in enumerate(((s.depth[cut], "depth of cut (mm)"), (s.Fc[cut] / 1e3, "Fc (kN)"))):
        ax[row].scatter(a, values, s=2, alpha=0.25, color="C0", lw=0, label="(state, pick) in rock")
        if values.size:
            x, y = _envelope(a, values)
            ax[row].plot(x, y, color="C3", lw=1.2, label=f"largest per {ENVELOPE_BIN:g} deg")
            ax[row].legend(fontsize="small", loc="upper right")
        ax[row].set_ylabel(label)
    ax[1].set_xlabel("pick angle about the head axis from the face normal (deg)")
    ax[1].set_xlim(-180, 180)
    _grid(ax)
    fig.suptitle(title or "depth of cut and cutting force against the head angle")
    fig.tight_layout()
    return fig


def figure_lacing(names, fc_mean: np.ndarray, f_peak: np.ndarray, volume: np.ndarray, title: str = "") -> Figure:
    """The lacing's load balance: per pick the mean cutting force while it cuts, its peak force, and the rock
    it removed (mm^3)."""
    fig = Figure(figsize=(max(10, 0.14 * len(names)), 7))
    ax = fig.subplots(2, 1, sharex=True)
    k = np.arange(len(names))
    ax[0].bar(k, f_peak / 1e3, color="C3", alpha=0.5, label="peak |F|")
    ax[0].bar(k, fc_mean / 1e3, color="C0", width=0.5, label="mean Fc while cutting")
    ax[0].set_ylabel("force (kN)")
    ax[0].legend(fontsize="small")
    ax[1].bar(k, volume / 1e6, color="C2")
    ax[1].set_ylabel("rock removed (dm$^3$)")
    step = max(1, len(names) // 36)
    ax[1].set_xticks(k[::step], [names[i] for i in k[::step]], rotation=90, fontsize="x-small")
    ax[1].set_xlabel("pick")
    _grid(ax)
    fig.suptitle(title or "load balance of the lacing")
    fig.tight_layout()
    return fig


def figure_face(z: np.ndarray, y: np.ndarray, depth: np.ndarray, title: str = "") -> Figure:
    """The rock face after the run in the face view (:mod:`.face`: seen from the machine, +z to the right):
    how deep it was cut (mm) over the face plane; ``z`` ``(nz,)``, ``y`` ``(ny,)`` mm the cell centres,
    ``depth`` ``(ny, nz)`` mm."""
    fig = Figure(figsize=(8, 7))
    ax = fig.subplots()
    h = z[1] - z[0] if z.size > 1 else 1.0
    image = ax.imshow(depth, origin="lower", cmap="viridis", aspect="equal",
                      extent=(z[0] - h / 2, z[-1] + h / 2, y[0] - h / 2, y[-1] + h / 2))
    fig.colorbar(image, ax=ax, label="depth cut below the face (mm)", shrink=0.7)
    face_axes(ax)
    ax.set_title(title or "rock face after the run")
    fig.tight_layout()
    return fig


def save_loads_figures(sample: LoadsSample, summary, surface, directory: str | Path, dpi: int = 120) -> list[Path]:
    """The four loads figures into ``directory`` (PNG): ``loads_torque_power.png``, ``loads_depth_force.png``,
    ``loads_lacing.png``, ``loads_face.png``; returns the paths written."""
    figures = {
        "loads_torque_power.png": figure_torque_power(sample),
        "loads_depth_force.png": figure_depth_force(sample),
        "loads_lacing.png": figure_lacing(summary.pick_names, summary.pick_Fc_mean, summary.pick_F_peak,
                                          summary.pick_volume),
        "loads_face.png": figure_face(surface.z, surface.y, surface.depth()),
    }
    drawn = f"drawn from {sample.t.size} of the run's states (the tables have them all)" if sample.decimated else None
    over_time = ("loads_torque_power.png", "loads_depth_force.png")
    return [save_figure(fig, Path(directory) / name, dpi, drawn if name in over_time else None)
            for name, fig in figures.items()]
