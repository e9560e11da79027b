"""The six moving bodies drawn in the side view (the plane of the boom): each body's frame (origin, x and y
axes) and centre of mass, the chain between them and the lift cylinder -- the figure of MODEL.md's "Bodies and
forces".  It reads the link motion computed by the kinematics; it computes none."""

from __future__ import annotations

from matplotlib.figure import Figure

from ..model.bodies import BODY_NAMES

ORIGINS = ("O1", "O2", "O7", "O3", "O4", "O5")


def figure_bodies(links, dynamics=None, state: int = 0, axis_length: float = 350.0, title: str = "") -> Figure:
    """Side view (x right, y up, mm) of the bodies at ``state`` of ``links``
    (:class:`~roadheader.kinematics.chain.LinkMotion`): frames, centres of mass (from ``dynamics``, if given)
    and the chain O1 - O2 - O7 - O3 with the cylinder O4 - O5."""
    o = links.origin[state]
    R = links.rotation[state]
    fig = Figure(figsize=(11, 4.2))
    ax = fig.subplots()
    chain = o[[0, 1, 2, 3]]
    ax.plot(chain[:, 0], chain[:, 1], "-", color="0.55", lw=6, solid_capstyle="round", zorder=1, label="turntable (O1-O2), boom and sleeve, head")
    ax.plot(o[[4, 5], 0], o[[4, 5], 1], "-", color="C1", lw=5, solid_capstyle="round", zorder=1, label="lift cylinder")
    ax.plot([o[5, 0], o[1, 0]], [o[5, 1], o[1, 1]], ":", color="C1", lw=1.5, zorder=1)
    for b, name in enumerate(BODY_NAMES):
        x, y = o[b, 0], o[b, 1]
        for k, color in ((0, "C3"), (1, "C2")):
            d = R[b, :, k] * axis_length
            ax.annotate("", (x + d[0], y + d[1]), (x, y), arrowprops=dict(arrowstyle="->", color=color, lw=1.4))
        ax.plot(x, y, "ko", ms=4, zorder=3)
        offset = {1: (6, -14), 3: (-70, -18), 5: (6, -14)}.get(b, (6, 6))
        ax.annotate(f"{ORIGINS[b]}: {name}", (x, y), xytext=offset, textcoords="offset points", fontsize=8)
        body = dynamics.bodies[b] if dynamics is not None else None
        if body is not None:
            c = o[b] + R[b] @ body.com
            ax.plot(c[0], c[1], marker="o", ms=9, mfc="none", mec="C0", mew=1.5, zorder=3)
            ax.annotate(f"{body.mass:g} kg", (c[0], c[1]), xytext=(5, 5), textcoords="offset points", fontsize=7,
                        color="C0")
    ax.plot([], [], color="C3", label="body x axis")
    ax.plot([], [], color="C2", label="body y axis")
    ax.plot([], [], "o", mfc="none", mec="C0", label="centre of mass")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    ax.set_title(title or "body frames (z out of the page: every pivot axis but the slew's)")
    fig.tight_layout()
    return fig
