"""The compiled cutting kernel: depth of cut, force and rock removal of every pick at every state, in time order.

The rock surface is a height field over the face plane (:mod:`~roadheader.cutting.surface`): a grid of cells
in (z, y) with spacing h, each holding ``x_s``, the depth to which rock has been removed along the ray parallel
to x through its centre (rock occupies ``x >= x_s``).  Each cell also remembers which pass raised it last and its
value before that pass: a pick's *pass* is a run of consecutive states in which it removes rock, and a pick
must not see the rock it removed itself a step ago as the surface it cuts.

Per state, in two passes over the picks (so that no pick sees another's cut of the same instant):

1. **depth and force.**  The tip ``p = o3 + R r1`` and its velocity ``v = v3 + omega x (R r1)`` come from the
   head link.  With ``x_s`` the surface before this pick's pass (interpolated bilinearly), the tip is in rock
   where ``p_x > x_s``; its depth of cut d is its distance to that surface measured back along ``n``, the
   outward normal of the envelope at the tip (the surface a pick leaves behind: normal to the cutting
   direction to within the feed over the tip speed): the root of ``(p - s n)_x = x_s((p - s n)_z, (p - s n)_y)``,
   kept in a bracket and found by regula falsi to 1e-4 mm.  Measured along the normal rather than along x, the
   depth stays well conditioned where the surface is nearly parallel to x (at the top and bottom of the cut).
   Then the force: a classic model's ``Fc = C d^2``, ``Fn = normal_ratio Fc``, or the relief model's
   (:mod:`~roadheader.cutting.rock`, :func:`_chip`), which first looks sideways along the pick's band in the
   surface for the nearest neighbour groove (:func:`_neighbour`): its distance s gives the relief s/d, and
   whether the ridge between breaks out with the chip (the pick's footprint then runs to it) or stays (the
   footprint is the groove with walls at the breakout angle); the section of rock that footprint removes per mm
   of travel (:func:`_section`) is what the force pays for, at the law's specific energy of the chip.  Then
   the rock's force on the tip is
   ``F = -Fc t - Fn m``, with ``t = v / |v|`` and ``m`` the pick's (outward) axis made normal to ``t``: Fn
   pushes the pick out of the rock, back along its axis.  The head drive's torque against cutting is
   ``T3 = -u . sum (p - o3) x F`` (u the head axis), the power the rock absorbs ``P = sum Fc |v| = -sum F . v``.
2. **rock removal.**  Each pick cuts a band: its footprint, the polyline A -> tip -> B: along the head's
   profile (:class:`~roadheader.model.picks.Picks`) for a classic model, the chip's section for the relief model.  The footprint's sweep from the last state to this one (a
   quadrilateral per segment, two triangles each) is rasterized into the grid: every cell whose centre lies in it
   gets ``x_s = max(x_s, x)`` with x interpolated linearly over its triangle.  The quadrilaterals are a few
   rows of a few cells each, so what costs is the setup per row, not the cells: a convex one is rasterized in
   one pass over its rows, both triangles at once (:func:`_quad`).  A sweep thinner than a cell (a
   footprint turning over the top or bottom of the head, or moving along x) is split at its position half a
   step in (the cubic through the positions and velocities at both ends), so that the cells its arc reaches
   beyond the chord are cut too.  The raised amounts times h^2 are the volume removed.

Units inside: mm, s, N; T3 is returned in N m and P in kW.  The first state of a run only places the picks
(there is no sweep before it): its depths are 0.

The packed arrays (the per-state rows, the pick record, the carried state) are :mod:`~roadheader.cutting.layout`'s.
:func:`cut` is the loop over the states; each pass is a function of its own (:func:`_forces`, :func:`_removal`),
and so are the depth of cut (:func:`_depth`) and the rasterizing of one quadrilateral or triangle of a sweep
(:func:`_quad`, :func:`_raise`): a new cutting model replaces the one it changes.

Compile time: numba inlines an ``inline`` helper at the IR level, once per call site and again for every site
inside it, and the cost grows with the function it lands in (118 sites in one function took 19 of the 34 s of
a cold compile).  So the helpers run per pick and state (:func:`_depth`, :func:`_height`, :func:`_neighbours`, ...)
are inlined, each from one call site (a loop over the corners, the two sides, the bisections), and what runs
once per state, per sweep or per quadrilateral (:func:`_forces`, :func:`_removal`, :func:`_sweep`,
:func:`_quad`, :func:`_placed`, ...) is a compiled function of its own, which LLVM may still inline (inlined by
numba, :func:`_quad` doubled the cold compile, 16 -> 31 s, for 5 % faster rasterizing).  So are :func:`_chip`
(numba copies an inlined callee's IR, scope and all, block by block, at every level of the nesting: the relief
model's chip, its neighbour scan and their reads inlined into :func:`_forces` made that pass nearly half the
compile) and :func:`_raise` (the rare triangle-by-triangle fallback of :func:`_quad`); outputs and speed
are the same.  The small helpers that a function calls from several sites to build its tuples
(:func:`_carried` four times in :func:`_placed`, :func:`_hermite_mid` four in :func:`_between`; :func:`_turn`,
:func:`_edge`, :func:`_at` and :func:`_plane` in :func:`_quad`) are compiled once each, not copied to every site:
a few dozen instructions, LLVM inlines them (outputs bit-identical, speed the same; 8 % fewer of numba's Python
calls in the cold compile: benchmarks/bench_compile.py).  A record's nested array (``carry.foot``) is
passed as ``[:]``, the type of a row of ``foot``: one compiled :func:`_placed`, not two.  (Out of line,
:func:`_height` would save another fifth of the compile but costs 30 % of the kernel's speed: LLVM leaves it a
call.)
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import cross, inline, jit, rot
from ..kinematics.layout import FORCE, MOMENT, OMEGA, ORIGIN, ROTATION, VELOCITY
from .layout import S_DV, S_N_CUTTING, S_P, S_T3, S_WRENCH, STATE

#: Rows of the per-state output (:data:`~roadheader.cutting.layout.STATE`).
STATE_ROWS = STATE.size
#: The depth of cut's root finding: its tolerance (mm; on the depth and on the residual) and most evaluations.
DEPTH_TOLERANCE = 1e-4
MAX_ITERATIONS = 40


@inline
def _cell(z, y, z0, y0, inv_h, nz, ny):
    """The grid cell below (z, y) and the offsets in it, for bilinear interpolation: ok, iy, iz, ay, az."""
    fz, fy = (z - z0) * inv_h, (y - y0) * inv_h
    iz, iy = int(math.floor(fz)), int(math.floor(fy))
    return 0 <= iz < nz - 1 and 0 <= iy < ny - 1, iy, iz, fy - iy, fz - iz


#: Added before truncating to an int, so that truncation floors (exact for |v| < 2^30 cells).
_OFFSET = float(1 << 30)


@inline
def _floor(v):
    """floor(v) as an int, without a call (v in cells, |v| < 2^30)."""
    return int(v + _OFFSET) - (1 << 30)


@inline
def _ceil(v):
    """ceil(v) as an int, without a call (v in cells, |v| < 2^30)."""
    return (1 << 30) - int(_OFFSET - v)


@inline
def _surface(cells, before, jy, jz, current):
    """Cell (jy, jz)'s surface as a pick in pass ``current`` sees it: before that pass, if the pass raised the
    cell.  ``before`` is read only then: most reads are of cells no pass of this pick has touched, and each
    array read per corner costs its cache lines (so a cell's x and tag share one record)."""
    rec = cells[jy, jz]
    x = rec.x
    if rec.tag == current:
        x = before[jy, jz]
    return x


@inline
def _link(a):
    """A packed link ``a`` (``(24,)``, :data:`~roadheader.kinematics.layout.LINK`) as (origin, rotation 9-tuple
    row-major, omega, origin velocity)."""
    return ((a[ORIGIN], a[ORIGIN + 1], a[ORIGIN + 2]),
            (a[ROTATION], a[ROTATION + 1], a[ROTATION + 2], a[ROTATION + 3], a[ROTATION + 4], a[ROTATION + 5],
             a[ROTATION + 6], a[ROTATION + 7], a[ROTATION + 8]),
            (a[OMEGA], a[OMEGA + 1], a[OMEGA + 2]), (a[VELOCITY], a[VELOCITY + 1], a[VELOCITY + 2]))


@jit(nogil=True)
def _carried(o, R, w, v, x0, x1, x2):
    """The point fixed at (x0, x1, x2) in a link (origin o, rotation R, omega w, origin velocity v): its
    position and velocity."""
    q0, q1, q2 = rot(R, x0, x1, x2)
    c0, c1, c2 = cross(w[0], w[1], w[2], q0, q1, q2)
    return (o[0] + q0, o[1] + q1, o[2] + q2), (v[0] + c0, v[1] + c1, v[2] + c2)


@jit(nogil=True)
def _hermite_mid(p0, p1, v0, v1, eighth_dt):
    """The point half way along the cubic from p0 (velocity v0) to p1 (v1) over dt: (p0 + p1) / 2 +
    (v0 - v1) dt / 8."""
    return (0.5 * (p0[0] + p1[0]) + (v0[0] - v1[0]) * eighth_dt, 0.5 * (p0[1] + p1[1]) + (v0[1] - v1[1]) * eighth_dt,
            0.5 * (p0[2] + p1[2]) + (v0[2] - v1[2]) * eighth_dt)


@inline
def _by_height(P0, P1, P2):
    """The triangle's vertices ordered by y (the face plane's height)."""
    if P0[1] > P1[1]:
        P0, P1 = P1, P0
    if P1[1] > P2[1]:
        P1, P2 = P2, P1
    if P0[1] > P1[1]:
        P0, P1 = P1, P0
    return P0, P1, P2


@inline
def _slope(a, b):
    """dz/dy along the edge a -> b (0 for a level edge)."""
    dy = b[1] - a[1]
    return (b[2] - a[2]) / dy if dy != 0.0 else 0.0


@inline
def _height(z, y, current, cells, before, frame, inv_h):
    """The surface x_s at (z, y) (mm) as a pick in pass ``current`` sees it, interpolated bilinearly: (inside
    the grid, x_s)."""
    ny, nz = cells.shape
    ok, iy, iz, ay, az = _cell(z, y, frame.z0, frame.y0, inv_h, nz, ny)
    if not ok:
        return False, 0.0
    height = 0.0
    for k in range(4):  # the corners (iy, iz), (iy, iz + 1), (iy + 1, iz), (iy + 1, iz + 1); unrolled by LLVM
        jy, jz = np.uint64(iy + (k >> 1)), np.uint64(iz + (k & 1))  # in the grid (_cell): no wraparound check
        weight = (az if k & 1 else 1.0 - az) * (ay if k >> 1 else 1.0 - ay)
        height += weight * _surface(cells, before, jy, jz, current)
    return True, height


@inline
def _gap(tx, ty, tz, ex, ey, ez, sg, current, cells, before, frame, inv_h):
    """The rock in front of the point ``sg`` (mm) along e from the tip, as a gap along x: (inside the grid, gap)."""
    ok, height = _height(tz + sg * ez, ty + sg * ey, current, cells, before, frame, inv_h)
    return ok, tx + sg * ex - height


@inline
def _crossing(tx, ty, tz, ex, ey, ez, sg, step, half, last, off, current, cells, before, frame, inv_h):
    """One step of :func:`_neighbours` on one side, from ``sg - step`` (gap ``last``) to ``sg``: (still
    scanning, the neighbour's distance or inf, the gap at sg).  A crossing is narrowed by two bisections, then
    interpolated linearly between its ends: s varies continuously with the rock."""
    lo, glo, hi, ghi = sg - step, last, sg, 0.0
    g = 0.0
    for it in range(3):  # the step's end, then the two bisections (one call site: compile time)
        at = sg if it == 0 else 0.5 * (lo + hi)
        ok, gm = _gap(tx, ty, tz, ex, ey, ez, at, current, cells, before, frame, inv_h)
        if it == 0:
            if not ok:
                return False, math.inf, last
            if gm > half:
                return True, math.inf, gm
            g = ghi = gm
        elif ok and gm <= half:
            hi, ghi = at, gm
        else:
            lo, glo = at, gm if ok else glo
    return False, hi - (hi - lo) * (half - ghi) / (glo - ghi) + off, g


#: The neighbour scan's step (:func:`_neighbours`) as a fraction of the width at half depth of a groove as deep as
#: the pick's chip, and its most cells.  A whole width steps over no groove as deep, only shallower (narrower)
#: ones; against half a width it halves the scan's reads and moves the cutting cycle's specific energy by
#: -0.28 %, its mean head torque by -0.38 % and its peak by 5e-8 (the lifting cycle: +0.003 %, +0.004 %, 0); the
#: lacing-72 study's 48 designs by at most 0.32 % (specific energy) and 0.41 % (mean torque), their ranking by
#: specific energy not at all (docs/MODEL.md).
SCAN_STEP = 1.0
SCAN_CELLS = 4


@inline
def _neighbours(tx, ty, tz, ex, ey, ez, per_gap, d, tan_b, floor, reach, limit, current, cells, before, frame,
                inv_h):
    """How far (mm) the nearest neighbour grooves lie on either side, along -e and +e (e a unit vector,
    inertial), of a tip at (tx, ty, tz) cutting a chip d deep (mm); inf if none within ``reach``.  ``per_gap``:
    depth along the normal per mm of gap along x (:func:`_chip`).

    Stepping from the tip on both sides at once, a neighbour's groove is where the rock in front of a tip moved
    there would be at most half this one's depth of cut ((q_x - x_s) per_gap <= d / 2), against the surface as
    it was before pass ``current``.  That is the groove's wall half way down: its centre lies ``tan_b d / 2``
    (the wall's breakout) further on.  The step is a cell, or up to :data:`SCAN_CELLS` cells but at most
    :data:`SCAN_STEP` of the width at half depth of a groove as deep as this one (``2 floor + tan_b d``), so
    that no such groove is stepped over.
    Once one side's is found, the other side is looked at only up to ``limit`` (what matters beyond the nearest
    is only whether a groove is near enough to break out to): a farther one is reported as inf.
    """
    h = frame.h
    step = h * max(1, min(SCAN_CELLS, int(SCAN_STEP * (2.0 * floor + tan_b * d) * inv_h)))
    steps = int(reach / step) + 1
    half = 0.5 * d / per_gap
    off = 0.5 * tan_b * d
    last_a = last_b = d / per_gap
    s_a = s_b = math.inf
    live_a = live_b = True
    for k in range(1, steps + 1):
        sg = k * step
        for side in range(2):  # -e, then +e (one call site: compile time)
            if live_a if side == 0 else live_b:
                sign = 2.0 * side - 1.0
                live, s, last = _crossing(tx, ty, tz, sign * ex, sign * ey, sign * ez, sg, step, half,
                                          last_a if side == 0 else last_b, off, current, cells, before, frame,
                                          inv_h)
                if side == 0:
                    live_a, s_a, last_a = live, s, last
                else:
                    live_b, s_b, last_b = live, s, last
        if not (live_a or live_b) or (min(s_a, s_b) < math.inf and sg + off > limit):
            break
    return s_a, s_b


@inline
def _depth(tx, ty, tz, nx, ny_, nz_, radius, current, cells, before, frame, inv_h):
    """The depth of cut (mm) of a tip at (tx, ty, tz) with the envelope's outward normal n (inertial), against
    the surface as it was before pass ``current`` (module docstring); 0 when the tip is not in rock.  ``inv_h``
    is 1 / frame.h (divided once per chunk).

    f(s): how far the point s back along the normal is in rock (x beyond the surface as it was before this
    pass): f(0) > 0 when the tip is in rock, f(d) = 0 at the depth of cut.  The surface is only piecewise smooth
    (bilinear cells, and other passes' cuts), so the root is kept in a bracket [lo, hi] with f(lo) > 0 >= f(hi):
    first from the flat-face estimate f(0) / n_x (doubled until it brackets, at most the tip's radius), then by
    regula falsi (Illinois).  Returns d and f(0) (the tip's gap along x to the surface, read again by
    :func:`_chip`; 0 when the tip is outside the grid).
    """
    d = 0.0
    lo = flo = hi = fhi = s = gap = 0.0
    bracketed = False
    kept = 0
    for it in range(MAX_ITERATIONS):
        ok, height = _height(tz - s * nz_, ty - s * ny_, current, cells, before, frame, inv_h)
        if not ok:
            break
        f = tx - s * nx - height
        if it == 0:
            gap = f
            if not f > 0.0:
                break                                  # the tip is not in rock
            flo = f
            s = d = min(f / nx, radius)
            continue
        d = s
        if abs(f) <= DEPTH_TOLERANCE:
            break
        if f > 0.0:
            lo, flo = s, f
            if kept == 1:
                fhi *= 0.5                             # Illinois: the end kept twice counts half
            kept = 1
        else:
            hi, fhi, bracketed = s, f, True
            if kept == -1:
                flo *= 0.5
            kept = -1
        if not bracketed:
            if s >= radius:
                break
            s = min(2.0 * s, radius)
        elif hi - lo <= DEPTH_TOLERANCE:
            break
        else:
            s = hi - fhi * (hi - lo) / (fhi - flo)
    return d, gap


#: The most samples per side of a chip's section (:func:`_section`): a cell each (the rock update's resolution: at 8 a side
#: the simulated test's thin chips at s/d 0.2 cost a fifth of what 64 give), coarser only on a footprint wider.
SECTION_SAMPLES = 64


@inline
def _section(tx, ty, tz, ex, ey, ez, nx, ny_, nz_, cy, cz, per_gap, flat_a, end_a, slope_a, cap_a, flat_b, end_b,
             slope_b, cap_b, current, cells, before, frame, inv_h):
    """The rock a footprint removes per mm of the tip's travel (mm^2: the volume its sweep takes, as the rock
    update rasterizes it), and the thickest rock it cuts (mm, along the normal), against the surface as it was
    before pass ``current``.

    The footprint runs across the band (e, inertial) from the tip (tx, ty, tz): on the side -e flat to
    ``flat_a``, then a wall rising towards the face (-n, n the envelope's normal into the rock) to ``end_a``, 1 mm
    up per ``slope_a`` mm across (tan of its angle from the normal); on +e likewise (``flat_b``, ``end_b``,
    ``slope_b``).  At a point P(u) of it the rock
    is ``P_x - x_s(P_z, P_y)`` thick along x (the grid's rays), and the footprint moving along the unit
    direction c sweeps ``|(dP/du)_z c_y - (dP/du)_y c_z|`` of the face plane per mm of travel and du: the
    integral of their product over u (trapezoid rule on samples a cell apart, at most :data:`SECTION_SAMPLES` a
    side) is the volume per mm.  The thickness along the normal is the x-thickness times ``per_gap``
    (:func:`_chip`).  Off the tip, the x-thickness counted is at most ``cap_a`` on side -e, ``cap_b`` on +e
    (mm; inf: all of it): rock standing higher is not this chip's (the core between two heads, :func:`_chip`);
    at each end of the footprint, at most the x-thickness of the sample inwards (the bilinear read there reaches
    half a cell beyond the footprint, into rock its sweep does not remove)."""
    n_a = max(1, min(SECTION_SAMPLES, int(end_a * inv_h) + 1))
    n_b = max(1, min(SECTION_SAMPLES, int(end_b * inv_h) + 1))
    du_a, du_b = end_a / n_a, end_b / n_b
    area = thick = tip = inward = 0.0
    for j in range(n_a + n_b + 1):  # one call site of _height: compile time
        i = -j if j <= n_a else j - n_a               # the tip, then each side from the tip outwards
        u = i * du_a if i < 0 else i * du_b
        au = -u if i < 0 else u
        flat = flat_a if i < 0 else flat_b
        tan_b = slope_a if i < 0 else slope_b
        wall = au > flat
        level = (au - flat) / tan_b if wall else 0.0
        px, py, pz = tx + u * ex - level * nx, ty + u * ey - level * ny_, tz + u * ez - level * nz_
        ok, height = _height(pz, py, current, cells, before, frame, inv_h)
        t = px - height if ok else 0.0
        if i != 0:
            t = min(t, cap_a if i < 0 else cap_b)
        if i == -n_a or i == n_b:
            # the footprint's end reads the surface bilinearly, so half a cell of rock beyond it, which no
            # pass of this footprint removes (a cliff there, the core's or the cut's side, would be charged at
            # every pass): it counts at most the rock of the sample inwards
            t = min(t, inward)
        if i == 0:
            tip = t
        inward = tip if j == n_a else t               # the next sample's inwards: side +e starts at the tip
        if t > 0.0:
            # dP/du: e, and on a wall the rise towards the face (-n / tan_b per mm, away from the tip)
            rise = (1.0 if i > 0 else -1.0) / tan_b if wall else 0.0
            sweep = abs((ez - rise * nz_) * cy - (ey - rise * ny_) * cz)
            weight = 0.5 * (du_a + du_b) if i == 0 else du_a if i < 0 else du_b
            if i == -n_a or i == n_b:
                weight *= 0.5
            area += weight * t * sweep
            thick = max(thick, t * sweep)
    return area, thick


@jit(nogil=True, borrowing=True)
def _chip(j, pk, d, gap, tx, ty, tz, nx, ny_, nz_, cy, cz, R, current, cells, before, frame, inv_h, foot, point):
    """The relief model (:mod:`~roadheader.cutting.rock`) for pick j at tip depth d (its gap along x
    to the surface ``gap``, :func:`_depth`): the chip's depth (the most rock in front of the groove's floor), its
    relief s/d (inf: unrelieved), Fc, Fn (N), the section of rock its footprint removes (mm^2, :func:`_section`),
    and its footprint into ``foot[j]`` (head frame): the groove's floor, ``floor`` to each side of the tip; then on
    each side, a neighbour groove closer than ``floor + 2 tan(beta_w) d`` breaks out with the chip (the footprint
    runs flat to the neighbour's centre); else the groove's wall rises at the breakout angle up to 2 d above the
    tip, or to the edge of the pick's band (``wall`` beyond the floor) if that is higher: it shaves the flanks of
    a ridge left between the bands, which would otherwise grow with every turn of a slow sump.  beta_w is the
    breakout angle as the pick's wear flat narrows it (the blunting law, :mod:`~roadheader.cutting.rock`).

    The force is the law's for its own chip (the ridge to a near neighbour, ``s d``, or an isolated groove, ``d
    (2 floor + tan(beta_w) d)``) scaled by the section the footprint really removes over that chip's: every
    rock the pass takes, its breakout and the flanks its walls shave included, is paid for at the law's specific
    energy of the chip (:meth:`~roadheader.cutting.rock.Rock.relief_forces`, its NumPy twin).
    ``point[j]`` says whether ``foot[j]`` is the tip alone (out of rock); it is written only when it was not."""
    b0, b1, b2 = pk.band[0], pk.band[1], pk.band[2]
    fc = fn = area = 0.0
    x = math.inf
    if d <= 0.0 and point[j] == 0:                         # a point at the tip (written once: point[j] stays 1)
        for k in range(4):
            for m in range(3):
                foot[j, k, m] = pk.r1[m]
    point[j] = 0 if d > 0.0 else 1
    if d > 0.0:
        ex, ey, ez = rot(R, b0, b1, b2)
        # Rock in front of a point is read as its gap along x, made a depth along the normal by the ratio of the
        # two at the tip (the surface taken as plane over the chip's width: the gap along x alone would be far
        # too deep where the surface is steep, at the top and bottom of a cut).
        per_gap = d / gap                              # gap > 0 where d > 0 (_depth)
        # the chip's depth: the most rock in front of the groove's floor (at the tip or at the floor's edges),
        # so that a pick whose tip runs on the wall of an overlapping groove is charged for the rock it really
        # meets; at most what such a wall (at the breakout angle) rises over the floor's width
        most = d + 2.0 * pk.floor / pk.tan_breakout
        for k in range(2):
            sg = (k - 0.5) * pk.floor
            ok, height = _height(tz + sg * ez, ty + sg * ey, current, cells, before, frame, inv_h)
            if ok:
                d = max(d, min((tx + sg * ex - height) * per_gap, most))
        # the blunting law: a wear flat w wide narrows the chip's breakout and raises its force, by w / d
        blunt = pk.wear_width / d
        tan_b = pk.tan_breakout / (1.0 + pk.wear_breakout * blunt)
        spans = 2.0 * tan_b * d
        reach = max(pk.relief_full * d, spans + pk.floor)
        sides = _neighbours(tx, ty, tz, ex, ey, ez, per_gap, d, tan_b, pk.floor, reach, spans + pk.floor,
                            current, cells, before, frame, inv_h)
        near = min(sides[0], sides[1])
        flat_a = end_a = flat_b = end_b = 0.0
        slope_a = slope_b = tan_b
        for k in range(2):
            sign = 2.0 * k - 1.0                           # foot[0], foot[1] lie on -band, foot[2], foot[3] on +band
            s = sides[k]
            edge, inner = 3 * k, 1 + k                      # the footprint's end and the groove floor's edge
            for m in range(3):
                foot[j, inner, m] = pk.r1[m] + sign * min(pk.floor, s) * pk.band[m]
            slope = tan_b
            if s <= spans + pk.floor:
                flat = end = s
                for m in range(3):
                    foot[j, edge, m] = pk.r1[m] + sign * s * pk.band[m]
            else:
                # the chip's own wall (2 d high at the breakout angle), or to the band's edge at the sharp pick's
                # angle if that reaches farther: a blunt pick's narrower breakout does not raise a band-edge wall
                wall = max(spans, pk.wall)
                rise = max(2.0 * d, pk.wall / pk.tan_breakout)
                slope = wall / rise
                flat, end = pk.floor, pk.floor + wall
                for m in range(3):
                    foot[j, edge, m] = (pk.r1[m] + sign * (pk.floor + wall) * pk.band[m] - rise * pk.normal[m])
            if k == 0:
                flat_a, end_a, slope_a = flat, end, slope
            else:
                flat_b, end_b, slope_b = flat, end, slope
        # towards the core between two heads (pk.core) the chip is charged for the rock up to the level it cuts (d
        # thick in front of its footprint); the core's rock standing higher is a rib relieved on its far side by
        # the other head, which breaks off at its root rather than being chipped: the footprint still removes it
        # (docs/MODEL.md)
        cap = d / per_gap
        area, thick = _section(tx, ty, tz, ex, ey, ez, nx, ny_, nz_, cy, cz, per_gap, flat_a, end_a, slope_a,
                               cap if pk.core[0] else math.inf, flat_b, end_b, slope_b,
                               cap if pk.core[1] else math.inf, current, cells, before, frame, inv_h)
        # the chip is as deep as the thickest rock the footprint cuts (a wall shaving a tall flank cuts a deeper
        # chip than the tip's); its relief is its neighbour's distance over that depth, at least the least the
        # scan reports for a sharp pick (a neighbour whose wall is at the tip: its centre tan(beta) d / 2 away; a
        # blunt pick's narrower breakout would let the law's own chip, and so its section, shrink towards 0)
        d = max(d, thick)
        blunt = pk.wear_width / d
        tan_b = pk.tan_breakout / (1.0 + pk.wear_breakout * blunt)
        x = max(near / d, 0.5 * pk.tan_breakout)
        # the law's own chip (rock.reference_section): the ridge to a near neighbour, else an isolated groove; the
        # pass pays for the rock it removes at the law's specific energy (docs/MODEL.md)
        ref = x * d * d if x * d <= pk.floor + 2.0 * tan_b * d else d * (2.0 * pk.floor + tan_b * d)
        sharp = (pk.coef * d ** pk.exponent * (pk.relief_min + (1.0 - pk.relief_min) * min(x / pk.relief_full, 1.0))
                 * (1.0 + pk.wear_force * blunt) * area / ref)
        fc = sharp + pk.wear_fc
        fn = pk.normal_ratio * sharp + pk.wear_fn
    return d, x, fc, fn, area


@jit(nogil=True, borrowing=True)
def _forces(i, now, cuts, picks, carry, cells, before, frame, inv_h, tip_x, foot, point, depth, relief, area, Fc,
            Fn, F):
    """Pass 1 at state i: every pick's depth of cut, relief and force, against the rock as it was before its
    pass, into ``depth``, ``relief``, ``area`` (the chip's section, mm^2; 0 for a classic model), ``Fc``,
    ``Fn``, ``F`` (row i), the tips' x into ``tip_x`` and the footprints
    (head frame) into ``foot`` ``(p, 4, 3)``: A, E, F, B of the polyline A -> E -> F -> B, and into ``point``
    ``(p,)`` (int8) whether that footprint is one point at the tip (a relief pick out of rock; a classic model's
    never is).  ``now`` the head link (:func:`_link`).
    Returns T3 (N mm), P (N mm/s), the picks in rock, and the forces' sum (N) and moment about O3 (N mm)."""
    o, R, w, v = now
    w0, w1, w2 = w
    u0, u1, u2 = R[2], R[5], R[8]                          # the head axis, inertial
    torque = power = 0.0
    in_rock = 0
    sf0 = sf1 = sf2 = sm0 = sm1 = sm2 = 0.0
    for j in range(picks.shape[0]):
        pk = picks[j]
        # what decides whether the pick can be in rock first (its tip's x and the normal's): most picks are in
        # air (the cutting cycle: 70 % short of the face), and their tip's y, z and velocity are not needed
        r0 = R[0] * pk.r1[0] + R[1] * pk.r1[1] + R[2] * pk.r1[2]
        tx = o[0] + r0
        tip_x[j] = tx
        d = gap = ny_ = nz_ = r1_ = r2_ = ty = tz = 0.0
        nx = R[0] * pk.normal[0] + R[1] * pk.normal[1] + R[2] * pk.normal[2]
        current = 0
        if cuts and tx > frame.face_x and nx > 0.0:
            r1_ = R[3] * pk.r1[0] + R[4] * pk.r1[1] + R[5] * pk.r1[2]
            r2_ = R[6] * pk.r1[0] + R[7] * pk.r1[1] + R[8] * pk.r1[2]
            ty, tz = o[1] + r1_, o[2] + r2_
            ny_ = R[3] * pk.normal[0] + R[4] * pk.normal[1] + R[5] * pk.normal[2]
            nz_ = R[6] * pk.normal[0] + R[7] * pk.normal[1] + R[8] * pk.normal[2]
            c = carry[j]
            current = c.pass_id if c.cutting == 1 else 0   # 0: no pass yet, no cell is its own
            d, gap = _depth(tx, ty, tz, nx, ny_, nz_, pk.radius, current, cells, before, frame, inv_h)
        vx = vy = vz = speed = 0.0                          # a pick out of rock has no force: its speed is not read
        if d > 0.0:
            c0, c1, c2 = cross(w0, w1, w2, r0, r1_, r2_)
            vx, vy, vz = v[0] + c0, v[1] + c1, v[2] + c2
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        area_j = 0.0
        x = math.inf
        fc = fn = 0.0
        if pk.relief == 0:
            fc = pk.coef * d * d
            fn = pk.normal_ratio * fc
            for m in range(3):
                foot[j, 0, m], foot[j, 3, m] = pk.foot[0, m], pk.foot[1, m]
                foot[j, 1, m] = foot[j, 2, m] = pk.r1[m]
            point[j] = 0
        elif d > 0.0 or point[j] == 0:                      # else out of rock, its footprint the tip already
            inv_v = 1.0 / speed if speed > 0.0 else 0.0     # no travel: no sweep, no section
            d, x, fc, fn, area_j = _chip(j, pk, d, gap, tx, ty, tz, nx, ny_, nz_, vy * inv_v, vz * inv_v, R, current,
                                         cells, before, frame, inv_h, foot, point)
        fx = fy = fz = 0.0
        if fc > 0.0 and speed > 0.0:
            ex, ey, ez = vx / speed, vy / speed, vz / speed
            a0, a1, a2 = rot(R, pk.axis[0], pk.axis[1], pk.axis[2])
            along = a0 * ex + a1 * ey + a2 * ez
            m0, m1, m2 = a0 - along * ex, a1 - along * ey, a2 - along * ez
            mm = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
            if mm > 0.0:
                m0, m1, m2 = m0 / mm, m1 / mm, m2 / mm
            fx, fy, fz = -fc * ex - fn * m0, -fc * ey - fn * m1, -fc * ez - fn * m2
            k0, k1, k2 = cross(r0, r1_, r2_, fx, fy, fz)
            torque -= u0 * k0 + u1 * k1 + u2 * k2
            sf0, sf1, sf2, sm0, sm1, sm2 = sf0 + fx, sf1 + fy, sf2 + fz, sm0 + k0, sm1 + k1, sm2 + k2
            power += fc * speed
            in_rock += 1
        depth[i, j], Fc[i, j], Fn[i, j], relief[i, j], area[i, j] = d, fc, fn, x if d > 0.0 else 0.0, area_j
        F[i, j, 0], F[i, j, 1], F[i, j, 2] = fx, fy, fz
    return torque, power, in_rock, (sf0, sf1, sf2), (sm0, sm1, sm2)


@inline
def _deepen(cells, before, uy, iz, x, current, cell):
    """Raise cell (uy, iz) to x (mm) if that is deeper; a cell first raised by pass ``current`` keeps its value
    before.  Returns the volume removed, mm^3 (``cell`` the area of a cell, mm^2)."""
    at = cells[uy, iz]
    old = at.x
    xs = np.float32(x)                                 # as stored: the volume is the grid's own
    if xs > old:
        if at.tag != current:
            before[uy, iz] = old                       # the first raise of this pass
            at.tag = current
        at.x = xs
        return (np.float64(xs) - np.float64(old)) * cell
    return 0.0


@jit(nogil=True, borrowing=True)
def _raise(P0, P1, P2, current, cells, before, frame, inv_h, cell):
    """Raise every cell whose centre lies in the triangle P0 P1 P2 (inertial x, y, z, mm) to the triangle's x
    there (capped at its deepest corner, which only rounding can exceed), if that is deeper
    (:func:`_deepen`).  Returns the volume removed, mm^3 (``cell`` the area of a cell, mm^2)."""
    ny, nz = cells.shape
    z0, y0, h = frame.z0, frame.y0, frame.h
    mine = 0.0
    det = (P1[2] - P0[2]) * (P2[1] - P0[1]) - (P2[2] - P0[2]) * (P1[1] - P0[1])
    if det == 0.0:
        return mine                                        # a level triangle (the empty second sweep)
    cz = ((P1[0] - P0[0]) * (P2[1] - P0[1]) - (P2[0] - P0[0]) * (P1[1] - P0[1])) / det
    cy = ((P1[2] - P0[2]) * (P2[0] - P0[0]) - (P2[2] - P0[2]) * (P1[0] - P0[0])) / det
    top = max(P0[0], P1[0], P2[0])
    V0, V1, V2 = _by_height(P0, P1, P2)
    long, lower, upper = _slope(V0, V2), _slope(V0, V1), _slope(V1, V2)
    iy0 = max(_ceil((V0[1] - y0) * inv_h), 0)
    iy1 = min(_floor((V2[1] - y0) * inv_h), ny - 1)
    for iy in range(iy0, iy1 + 1):
        yc = y0 + iy * h
        za = V0[2] + (yc - V0[1]) * long  # the row's span: the long edge and a short one
        zb = V0[2] + (yc - V0[1]) * lower if yc < V1[1] else V1[2] + (yc - V1[1]) * upper
        iz0 = max(_ceil((min(za, zb) - z0) * inv_h), 0)
        iz1 = min(_floor((max(za, zb) - z0) * inv_h), nz - 1)
        x = P0[0] + cz * (z0 + iz0 * h - P0[2]) + cy * (yc - P0[1])
        step = cz * h
        uy = np.uint64(iy)  # unsigned: no wraparound check per access
        for iz in range(np.uint64(iz0), np.uint64(max(iz1 + 1, iz0))):
            mine += _deepen(cells, before, uy, iz, min(x, top), current, cell)
            x += step
    return mine


#: A quadrilateral of a sweep is rasterized in one pass when it is convex with every corner turning by more than
#: this sine of an angle: then neither of its triangles is thin, and each one's plane, evaluated across the
#: other, stays well conditioned near the diagonal where the two meet (else its two triangles are rasterized
#: one by one).
CONVEX_TOLERANCE = 1e-6


@jit(nogil=True)
def _turn(a, b, c):
    """At corner b of the path a -> b -> c (in the face plane, (z, y)): the cross product of the two edges, and
    the product of their squared lengths."""
    uz, uy, vz, vy = b[2] - a[2], b[1] - a[1], c[2] - b[2], c[1] - b[1]
    return uz * vy - uy * vz, (uz * uz + uy * uy) * (vz * vz + vy * vy)


@jit(nogil=True)
def _plane(P0, P1, P2):
    """dx/dz and dx/dy of the plane through the triangle P0 P1 P2 (its doubled area in the face plane not 0)."""
    dz1, dy1, dx1 = P1[2] - P0[2], P1[1] - P0[1], P1[0] - P0[0]
    dz2, dy2, dx2 = P2[2] - P0[2], P2[1] - P0[1], P2[0] - P0[0]
    r = 1.0 / (dz1 * dy2 - dz2 * dy1)
    return (dx1 * dy2 - dx2 * dy1) * r, (dz1 * dx2 - dz2 * dx1) * r


@jit(nogil=True)
def _edge(a, b, ccw):
    """The edge a -> b of a convex polygon (counter-clockwise in (z, y) if ``ccw``) as the bounds it sets on a
    row's span: ((z, y, dz/dy) of a left bound, (z, y, dz/dy) of a right bound), the other one unbounded.  A
    level edge (|dy| at most 1e-9 |dz|) bounds no row's span: the polygon lies on one side of it, so the rows'
    range does."""
    dy = b[1] - a[1]
    if abs(dy) <= 1e-9 * abs(b[2] - a[2]):
        return (-math.inf, 0.0, 0.0), (math.inf, 0.0, 0.0)
    line = (a[2], a[1], (b[2] - a[2]) / dy)
    if (dy > 0.0) == ccw:
        return (-math.inf, 0.0, 0.0), line
    return line, (math.inf, 0.0, 0.0)


@jit(nogil=True)
def _at(line, yc):
    """A bound of :func:`_edge` at row height yc."""
    return line[0] + (yc - line[1]) * line[2]


@jit(nogil=True, borrowing=True)
def _quad(P0, P1, P2, P3, current, cells, before, frame, inv_h, cell):
    """Raise every cell whose centre lies in the quadrilateral P0 P1 P2 P3 (inertial x, y, z, mm), the
    triangles P0 P1 P2 and P0 P2 P3 with x linear over each, to x there if that is deeper (:func:`_deepen`).
    Returns the volume removed, mm^3 (``cell`` the area of a cell, mm^2).

    Most quadrilaterals of a sweep are convex and small (a few rows of a few cells): then one pass over its
    rows does both triangles, which halves the rows' setup and the short inner loops (their exits are
    mispredicted).  A row's span is the intersection of its edges' half-planes (the greatest left bound, the
    least right one: no sorting of the corners), and x is the max or the min of the two triangles' planes:
    they meet on the diagonal P0 P2, so over a convex quadrilateral the piecewise linear x is their max where
    the surface folds one way, their min where it folds the other.  x is capped at the deepest corner, which
    only rounding can exceed.  Any other quadrilateral (a bow-tie, a corner turning back, a triangle with a
    corner twice) is rasterized triangle by triangle (:func:`_raise`)."""
    t0, l0 = _turn(P3, P0, P1)
    t1, l1 = _turn(P0, P1, P2)
    t2, l2 = _turn(P1, P2, P3)
    t3, l3 = _turn(P2, P3, P0)
    tol = CONVEX_TOLERANCE * CONVEX_TOLERANCE
    ccw = t0 > 0.0
    if not (((t0 > 0.0) == ccw and (t1 > 0.0) == ccw and (t2 > 0.0) == ccw and (t3 > 0.0) == ccw)
            and t0 * t0 > tol * l0 and t1 * t1 > tol * l1 and t2 * t2 > tol * l2 and t3 * t3 > tol * l3):
        mine = 0.0
        for tri in ((P0, P1, P2), (P0, P2, P3)):  # one call site: compile time
            mine += _raise(tri[0], tri[1], tri[2], current, cells, before, frame, inv_h, cell)
        return mine
    ny, nz = cells.shape
    z0, y0, h = frame.z0, frame.y0, frame.h
    cz1, cy1 = _plane(P0, P1, P2)
    cz2, cy2 = _plane(P0, P2, P3)
    # +1: the surface folds so that each triangle's plane lies above the other's over it (x = max); -1: below
    # (x = -max(-x1, -x2) = min)
    s = 1.0 if P1[0] >= P0[0] + cz2 * (P1[2] - P0[2]) + cy2 * (P1[1] - P0[1]) else -1.0
    top = max(P0[0], P1[0], P2[0], P3[0])
    L0, R0 = _edge(P0, P1, ccw)
    L1, R1 = _edge(P1, P2, ccw)
    L2, R2 = _edge(P2, P3, ccw)
    L3, R3 = _edge(P3, P0, ccw)
    iy0 = max(_ceil((min(P0[1], P1[1], P2[1], P3[1]) - y0) * inv_h), 0)
    iy1 = min(_floor((max(P0[1], P1[1], P2[1], P3[1]) - y0) * inv_h), ny - 1)
    sa, sb = s * cz1 * h, s * cz2 * h
    mine = 0.0
    for iy in range(iy0, iy1 + 1):
        yc = y0 + iy * h
        zl = max(_at(L0, yc), _at(L1, yc), _at(L2, yc), _at(L3, yc))
        zr = min(_at(R0, yc), _at(R1, yc), _at(R2, yc), _at(R3, yc))
        # kept within a cell of the grid: _ceil and _floor take |v| < 2^30 (a nearly level edge's bound is far)
        iz0 = _ceil(max((zl - z0) * inv_h, -1.0))
        iz0 = max(iz0, 0)
        iz1 = min(_floor(min((zr - z0) * inv_h, float(nz))), nz - 1)
        zc, dy = z0 + iz0 * h - P0[2], yc - P0[1]
        a = s * (P0[0] + cz1 * zc + cy1 * dy)
        b = s * (P0[0] + cz2 * zc + cy2 * dy)
        uy = np.uint64(iy)  # unsigned: no wraparound check per access
        for iz in range(np.uint64(iz0), np.uint64(max(iz1 + 1, iz0))):
            mine += _deepen(cells, before, uy, iz, min(s * max(a, b), top), current, cell)
            a += sa
            b += sb
    return mine


@jit(nogil=True, borrowing=True)
def _sweep(P, Q, current, cells, before, frame, inv_h, cell):
    """Rasterize the sweep of a footprint from P to Q (each its four points A, E, F, B, inertial): the three
    segments A -> E -> F -> B (E and F the groove floor's edges; both the tip for a classic model, whose middle
    segment is empty), each swept in a quadrilateral (:func:`_quad`).  Returns the volume removed, mm^3."""
    pa, pe, pf, pb = P
    ca, ce, cf, cb = Q
    mine = 0.0
    for q in ((pa, pe, ce, ca), (pe, pf, cf, ce), (pf, pb, cb, cf)):  # one call site: compile time
        mine += _quad(q[0], q[1], q[2], q[3], current, cells, before, frame, inv_h, cell)
    return mine


@jit(nogil=True, borrowing=True)
def _placed(link, f):
    """The footprint f ``(4, 3)`` (head frame) carried by ``link``: its four points and their velocities."""
    o, R, w, v = link
    a, va = _carried(o, R, w, v, f[0, 0], f[0, 1], f[0, 2])
    e, ve = _carried(o, R, w, v, f[1, 0], f[1, 1], f[1, 2])
    g, vg = _carried(o, R, w, v, f[2, 0], f[2, 1], f[2, 2])
    b, vb = _carried(o, R, w, v, f[3, 0], f[3, 1], f[3, 2])
    return (a, e, g, b), (va, ve, vg, vb)


@jit(nogil=True)
def _between(P, VP, Q, VQ, eighth_dt):
    """The footprint half way along the cubics from P (velocities VP) to Q (VQ) over a step of 8 eighth_dt."""
    return (_hermite_mid(P[0], Q[0], VP[0], VQ[0], eighth_dt), _hermite_mid(P[1], Q[1], VP[1], VQ[1], eighth_dt),
            _hermite_mid(P[2], Q[2], VP[2], VQ[2], eighth_dt), _hermite_mid(P[3], Q[3], VP[3], VQ[3], eighth_dt))


@jit(nogil=True)
def _off_chord(P, M, Q):
    """How far the middle footprint M lies from the chord P -> Q at its points (mm, the largest)."""
    worst = 0.0
    for k in range(4):
        for m in range(3):
            worst = max(worst, abs(M[k][m] - 0.5 * (P[k][m] + Q[k][m])))
    return worst


@jit(nogil=True, borrowing=True)
def _keep(j, foot, point, c):
    """Pick j's footprint ``foot[j]`` (point: ``point[j]``) kept in its carried state ``c`` as the next sweep's
    start and middle; not copied where it and both kept ones are the point at the tip (the same numbers)."""
    if not (point[j] == 1 and c.foot_point == 1 and c.start_point == 1):
        for k in range(4):
            for m in range(3):
                c.foot[k, m] = c.foot_start[k, m] = foot[j, k, m]
    c.foot_point = c.start_point = point[j]


#: Two steps' sweeps are rasterized as one when the middle footprint lies within this fraction of a cell of
#: their chord (1 %: 0.025 mm at the default cell; a pick 500 mm from the head axis at 40 rpm and 500 Hz is
#: 0.018 mm off the chord of two steps).
CHORD_TOLERANCE = 0.01


@jit(nogil=True, borrowing=True)
def _removal(now, mid, start, dt_mid, dt_now, pending, picks, run, carry, cells, before, frame, inv_h, tip_x,
             foot, point):
    """Pass 2, at every other state: every pick's footprint sweep from the state two back (head link ``start``,
    footprint ``carry.foot_start``) through the state before (``mid``, ``carry.foot``; when ``pending``) to this
    one (``now``, footprint ``foot``, head frame) removes rock, for the picks whose sweep can reach past the
    face; updates the picks' carried state.  Returns the volume removed, mm^3.

    Two steps are rasterized as one sweep when the middle footprint lies within :data:`CHORD_TOLERANCE` cells of
    the chord; else as two.  A sweep thinner than a cell (a footprint turning over the top or bottom of the head,
    or moving along x) follows its path: each step is split at its footprint's position half a step in, from
    the positions and velocities at both ends (cubic Hermite), so that the cells its arc reaches beyond the
    chord are cut too.  Without a pending step (a run's last state, after an unpaired one) the sweep is the one
    step from ``start``."""
    cell = frame.h * frame.h
    removed = 0.0
    for j in range(picks.shape[0]):
        pk, c = picks[j], carry[j]
        mine = 0.0
        fresh = False
        if max(tip_x[j], c.tip_x) + pk.reach > frame.face_x:
            fresh = c.cutting == 0
            if fresh:  # a new pass (tagged now; it keeps the id only if it removes rock)
                run.passes += 1
                c.pass_id = run.passes
            current = c.pass_id
            # a footprint that is one point at all the states (a relief pick out of rock) sweeps no area: its
            # quadrilaterals are left out whole (their degenerate determinants need not be exactly 0 under FMA)
            if not (point[j] == 1 and c.start_point == 1 and (c.foot_point == 1 or not pending)):
                P, VP = _placed(start, c.foot_start[:])  # [:]: the type of foot[j], one compile of _placed
                Q, VQ = _placed(now, foot[j])
                side = math.sqrt((Q[3][2] - Q[0][2]) ** 2 + (Q[3][1] - Q[0][1]) ** 2)
                area = 0.5 * abs((Q[3][2] - P[0][2]) * (Q[0][1] - P[3][1]) - (Q[0][2] - P[3][2]) * (Q[3][1] - P[0][1]))
                thick = area >= (1.0 if pending else 0.5) * frame.h * side
                if pending:
                    M, VM = _placed(mid, c.foot[:])
                    if thick and _off_chord(P, M, Q) <= CHORD_TOLERANCE * frame.h:
                        mine += _sweep(P, Q, current, cells, before, frame, inv_h, cell)
                    elif thick:
                        mine += _sweep(P, M, current, cells, before, frame, inv_h, cell)
                        mine += _sweep(M, Q, current, cells, before, frame, inv_h, cell)
                    else:
                        H = _between(P, VP, M, VM, 0.125 * dt_mid)
                        mine += _sweep(P, H, current, cells, before, frame, inv_h, cell)
                        mine += _sweep(H, M, current, cells, before, frame, inv_h, cell)
                        H = _between(M, VM, Q, VQ, 0.125 * dt_now)
                        mine += _sweep(M, H, current, cells, before, frame, inv_h, cell)
                        mine += _sweep(H, Q, current, cells, before, frame, inv_h, cell)
                elif thick:
                    mine += _sweep(P, Q, current, cells, before, frame, inv_h, cell)
                else:
                    H = _between(P, VP, Q, VQ, 0.125 * dt_now)
                    mine += _sweep(P, H, current, cells, before, frame, inv_h, cell)
                    mine += _sweep(H, Q, current, cells, before, frame, inv_h, cell)
        if fresh and mine == 0.0:
            # no cell took the new id (a cell raised adds volume): the next pass takes it, so that ids count real
            # passes, not every sweep of a pick in air (the cutting cycle: 2838 ids, not 158784; the cells' int32
            # tags then last ~6000 h at 1 kHz, not ~110 h)
            run.passes -= 1
        c.cutting = 1 if mine > 0.0 else 0
        c.volume += mine
        removed += mine
        c.tip_x = tip_x[j]
        _keep(j, foot, point, c)
    return removed


@inline
def _hold(picks, carry, tip_x, foot, point):
    """An unpaired state (its sweep waits for the next): the picks' footprints and tips are kept as the middle
    of the next sweep."""
    for j in range(picks.shape[0]):
        c = carry[j]
        c.tip_x = max(c.tip_x, tip_x[j])
        if not (point[j] == 1 and c.foot_point == 1):      # a point kept over a point: the same numbers
            for k in range(4):
                for m in range(3):
                    c.foot[k, m] = foot[j, k, m]
        c.foot_point = point[j]


@jit(nogil=True)
def cut(head, dt, picks, cells, before, frame, run, carry, depth, relief, area, Fc, Fn, F, state, final):
    """Cut the states of one chunk (module docstring), in order.

    ``head`` ``(n, 24)`` the head link (:data:`~roadheader.kinematics.layout.LINK`); ``dt`` ``(n,)`` s since the
    state before; ``picks`` ``(p,)`` :data:`~roadheader.cutting.layout.PICK` records.  The surface: ``cells``
    ``(ny, nz)`` :data:`~roadheader.cutting.surface.CELL` records (x mm, float32, and ``tag``, the pass that
    raised it last; 0: none), and per cell ``before`` (mm, float32), placed by ``frame`` (:class:`~roadheader.cutting.layout.Frame`).  Carried from state to state and
    chunk to chunk (updated): ``run`` ``(1,)`` :data:`~roadheader.cutting.layout.RUN` and ``carry`` ``(p,)``
    :data:`~roadheader.cutting.layout.PICK_RUN`.  ``final``: the chunk is the run's last (its last state's
    sweep is not left waiting for a pair; a bool, never omitted).  Every caller passes the same types
    (C-contiguous arrays; ``final`` a bool): each other combination is a compile of its own, cached beside it.
    Outputs: ``depth``, ``relief`` (s/d of the relief model; inf: unrelieved or a classic model; 0: not in
    rock), ``area`` (the relief model's chip section, mm^2: the rock the footprint removes per mm of travel; 0
    out of rock or for a classic model), ``Fc``, ``Fn`` ``(n, p)``, ``F`` ``(n, p, 3)``, ``state`` ``(STATE_ROWS, n)``
    (:data:`~roadheader.cutting.layout.STATE`).
    """
    n = head.shape[0]
    r = run[0]
    inv_h = 1.0 / frame.h
    tip_x = np.empty(picks.shape[0])
    foot = np.empty((picks.shape[0], 4, 3))
    point = np.zeros(picks.shape[0], dtype=np.int8)        # foot[j] is not yet the point at the tip
    for i in range(n):
        now = _link(head[i])
        torque, power, in_rock, force, moment = _forces(i, now, r.started == 1 and dt[i] > 0, picks, carry, cells,
                                                        before, frame, inv_h, tip_x, foot, point, depth, relief,
                                                        area, Fc, Fn, F)
        removed = 0.0
        if r.started == 0:
            for j in range(picks.shape[0]):
                carry[j].tip_x = tip_x[j]
                _keep(j, foot, point, carry[j])
            for k in range(head.shape[1]):
                r.start[k] = head[i, k]
        elif r.pending == 0 and not (final and i == n - 1):
            _hold(picks, carry, tip_x, foot, point)
            r.pending = 1
            r.dt_mid = dt[i]
        else:
            removed = _removal(now, _link(r.head), _link(r.start), r.dt_mid, dt[i], r.pending == 1, picks, r, carry,
                               cells, before, frame, inv_h, tip_x, foot, point)
            r.pending = 0
            for k in range(head.shape[1]):
                r.start[k] = head[i, k]
        for k in range(head.shape[1]):
            r.head[k] = head[i, k]
        r.started = 1
        state[S_T3, i] = torque * 1e-3                         # N mm -> N m
        state[S_P, i] = power * 1e-6                           # N mm/s -> kW
        state[S_N_CUTTING, i] = in_rock
        state[S_DV, i] = removed
        w = S_WRENCH
        state[w + FORCE, i], state[w + FORCE + 1, i], state[w + FORCE + 2, i] = force
        state[w + MOMENT, i] = moment[0] * 1e-3                # N mm -> N m
        state[w + MOMENT + 1, i] = moment[1] * 1e-3
        state[w + MOMENT + 2, i] = moment[2] * 1e-3
