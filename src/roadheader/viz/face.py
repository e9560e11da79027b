"""Where left and right are in every figure: the one face-view convention and the one way 3-D plots are drawn.

**Face view.**  What the operator sees from the machine, looking forward (+x) at the face, y up.  Since
z = x cross y, the machine's right is +z, so the face is drawn with

    u = z_t (mm, lateral: + = the machine's right, drawn to the RIGHT),  v = y_t (mm, up),

in the tunnel frame ``p_t = Ry(heading) p`` (:func:`~roadheader.planning.workspace.face_view`, the one
projection; at zero heading u is the inertial z).  Every face-view figure (``coverage_face``, ``plan_face``,
``loads_face``, the O3 panel of ``plan_motion``) labels its axes with :data:`U_LABEL` / :data:`V_LABEL`
through :func:`face_axes`, which also keeps the horizontal axis un-inverted; the interactive view's face panel
gets the same labels from :func:`plotly_face_axes` in its data.

**3-D plots** draw the inertial (x, y, z) as the plot's (X, Y, Z) = (z, x, y) (:data:`PLOT_ORDER`): y, the
slew axis, is vertical, and the permutation is even, so the drawing is right-handed like the machine (drawing
(x, z, y) would show it mirrored, its right head on the left).  Seen from behind the machine the right head is
on the right.
"""

from __future__ import annotations

import numpy as np

from ..planning.workspace import face_view

__all__ = ["face_view", "U_LABEL", "V_LABEL", "face_axes", "plotly_face_axes", "PLOT_ORDER", "plot_xyz",
           "AXIS_LABELS_3D", "label_3d"]

#: The face view's horizontal axis: + is the machine's right, drawn to the right.
U_LABEL = "u = z (mm; + = the machine's right)"
#: The face view's vertical axis.
V_LABEL = "v = y (mm, up)"


def face_axes(ax) -> None:
    """Make the matplotlib ``ax`` a face view: :data:`U_LABEL` increasing to the right, :data:`V_LABEL` up."""
    if ax.xaxis_inverted():
        ax.invert_xaxis()
    ax.set_xlabel(U_LABEL)
    ax.set_ylabel(V_LABEL)


def plotly_face_axes() -> dict:
    """The face view's axes as plotly layout entries (``xaxis``, ``yaxis``): u to the right, equal scales."""
    return {"xaxis": {"title": {"text": U_LABEL}, "autorange": True, "scaleanchor": "y", "automargin": True},
            "yaxis": {"title": {"text": V_LABEL}, "autorange": True, "automargin": True}}


#: Inertial axis drawn as the 3-D plot's X, Y, Z: (z, x, y), an even permutation (right-handed, y vertical).
PLOT_ORDER = (2, 0, 1)
#: The 3-D plot's axis labels in that order.
AXIS_LABELS_3D = ("z (mm, + right)", "x (mm, forward)", "y (mm, up)")


def plot_xyz(p: np.ndarray) -> np.ndarray:
    """Points ``p`` (..., 3) (inertial x, y, z) in the 3-D plot's axis order (..., 3)."""
    return np.asarray(p)[..., list(PLOT_ORDER)]


def label_3d(ax) -> None:
    """Label a matplotlib 3-D ``ax`` drawn in :data:`PLOT_ORDER`."""
    ax.set_xlabel(AXIS_LABELS_3D[0])
    ax.set_ylabel(AXIS_LABELS_3D[1])
    ax.set_zlabel(AXIS_LABELS_3D[2])
