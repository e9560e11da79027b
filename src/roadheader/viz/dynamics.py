"""Figures of the actuator loads: the four actuator forces with their gravity, inertia and cutting parts, and
the lift-cylinder pressure and the actuator powers, against time.

Plots read what :func:`~roadheader.dynamics.inverse_dynamics` computed; they compute nothing.  Forces in kN,
torques in kN m, pressure MPa, power kW.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .plots import save_figure

PARTS_STYLE = (("gravity", "C2"), ("inertia", "C1"), ("cutting", "C3"))
FORCES = (("F_H", "slew rack F_H (kN)"), ("F_Y", "lift cylinders F_Y (kN)"), ("F_S", "sleeve F_S (kN)"),
          ("T3", "head drive T3 (kN m)"))


def figure_forces(t: np.ndarray, c: Mapping[str, np.ndarray], title: str = "") -> Figure:
    """Each actuator's force (total, black) and its parts from gravity, inertia and cutting."""
    fig = Figure(figsize=(10, 9))
    ax = fig.subplots(4, 1, sharex=True)
    for k, (name, label) in enumerate(FORCES):
        ax[k].plot(t, c[name] / 1e3, color="k", lw=1.2, label="total")
        for part, color in PARTS_STYLE:
            ax[k].plot(t, c[f"{name}_{part}"] / 1e3, color=color, lw=0.8, label=part)
        ax[k].set_ylabel(label, fontsize="small")
        ax[k].grid(True, alpha=0.3)
    ax[0].legend(fontsize="x-small", ncol=4, loc="upper right")
    ax[-1].set_xlabel("t (s)")
    fig.suptitle(title or "actuator forces and their parts")
    fig.tight_layout()
    return fig


def figure_power(t: np.ndarray, c: Mapping[str, np.ndarray], title: str = "") -> Figure:
    """The lift-cylinder pressure and the power of each actuator."""
    fig = Figure(figsize=(10, 6))
    ax = fig.subplots(2, 1, sharex=True)
    if np.isfinite(c["p_Y"]).any():
        ax[0].plot(t, c["p_Y"], color="C0", lw=1)
    else:
        ax[0].text(0.5, 0.5, "no cylinder bore in the machine file", ha="center", transform=ax[0].transAxes)
    ax[0].set_ylabel("p_Y per cylinder (MPa)")
    for name, color in (("P_H", "C0"), ("P_Y", "C1"), ("P_S", "C2"), ("P_3", "C3")):
        ax[1].plot(t, c[name], color=color, lw=0.8, label=name)
    ax[1].set_ylabel("power (kW)")
    ax[1].legend(fontsize="x-small", ncol=4)
    for a in ax:
        a.grid(True, alpha=0.3)
    ax[-1].set_xlabel("t (s)")
    fig.suptitle(title or "lift-cylinder pressure and actuator power")
    fig.tight_layout()
    return fig


def save_dynamics_figures(t: np.ndarray, columns: Mapping[str, np.ndarray], paths: Mapping[str, Path],
                          decimated: bool = False, dpi: int = 120) -> list[Path]:
    """The figures ``paths["forces"]`` and ``paths["power"]`` (PNG); returns the paths written."""
    drawn = f"drawn from {t.size} of the run's states (the table has them all)" if decimated else None
    return [save_figure(draw(t, columns), paths[name], dpi, drawn)
            for name, draw in (("forces", figure_forces), ("power", figure_power))]
