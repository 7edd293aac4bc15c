"""Ray/cone intersection (lecture: "Intersections w/ Other Objects": quadrics, here the open cone of NFF ``c``).

The surface runs from a circle of radius r0 around the base point B to one of
radius r1 around the apex point A, with no end caps; r0 = r1 is a cylinder.
With the unit axis ``a = (A - B) / h`` and ``w = p - B``, a point p is on it
when its distance from the axis equals the radius at its height s = w . a::

    |w|^2 - (w . a)^2 = (r0 + k s)^2,   k = (r1 - r0) / h,   0 <= s <= h

Substituting the ray ``p = o + t dir`` gives a quadratic in t, like the
sphere's.  *Both* roots are checked against the height range 0 <= s <= h, so
a ray can pass the open end and hit the inside of the tube.

A *closed* cone or cylinder (``closed = true``) also has its two end caps:
the discs s = 0 (radius r0, normal -a) and s = h (radius r1, normal +a),
each a plane test ``t = (s_cap - (o - B) . a) / (dir . a)`` followed by the
disc's inside test, distance from the axis at most the radius.
"""

from __future__ import annotations

import numpy as np

from whitted.geometry.base import PrimitiveGroup
from whitted.kernels import jitable
from whitted.vector import cross, dot, norm, normalize


@jitable
def solve_quadratic(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real roots (t_small, t_large) of a t^2 + b t + c = 0, inf where there are none.

    The cone's ``a`` is 0 for rays parallel to its side, so this uses the
    form q = -(b + sign(b) sqrt(disc)) / 2, roots q / a and c / q, which keeps
    full precision as a -> 0 (then q / a runs off to infinity and c / q tends
    to the one root -c / b of the linear equation).
    """
    # Quadratic formula (as for the sphere), in its cancellation-free form.
    disc = b * b - 4.0 * a * c
    real = disc >= 0.0
    q = -0.5 * (b + np.copysign(np.sqrt(np.where(real, disc, 0.0)), b))
    r1 = q / np.where(a != 0.0, a, 1.0)  # a root beyond 1e308 (overflow) is as good as none
    r2 = c / np.where(q != 0.0, q, 1.0)
    r1 = np.where(real & (a != 0.0) & np.isfinite(r1), r1, np.inf)
    r2 = np.where(real & (q != 0.0) & np.isfinite(r2), r2, np.inf)
    return np.minimum(r1, r2), np.maximum(r1, r2)


@jitable
def hit_distance_cone(
    origins: np.ndarray,
    directions: np.ndarray,
    bases: np.ndarray,
    axes: np.ndarray,
    heights: np.ndarray,
    base_radii: np.ndarray,
    slopes: np.ndarray,
    t_min: float = 0.0,
) -> np.ndarray:
    """Smallest t > t_min on open cones (unit axes (M, 3), heights, base radii, slopes k), else inf."""
    # Quadric: substitute w = (o - B) + t dir into |w|^2 - (w . a)^2 - (r0 + k w . a)^2 = 0.
    oc = origins - bases
    d_a = dot(directions, axes)  # dir . a
    o_a = dot(oc, axes)  # height of the origin
    r_o = base_radii + slopes * o_a  # the surface's radius at the origin's height
    qa = dot(directions, directions) - (1.0 + slopes * slopes) * d_a * d_a
    qb = 2.0 * (dot(oc, directions) - o_a * d_a - slopes * d_a * r_o)
    qc = dot(oc, oc) - o_a * o_a - r_o * r_o
    t_small, t_large = solve_quadratic(qa, qb, qc)
    # Open ends: a root counts only if its height lies within 0 <= s <= h.
    best = np.inf + 0.0 * o_a  # no root yet, for each pair
    for t in (t_large, t_small):  # the smaller valid root wins
        s = o_a + np.where(np.isfinite(t), t, 0.0) * d_a  # the root's height on the axis
        ok = np.isfinite(t) & (t > t_min) & (s >= 0.0) & (s <= heights)
        best = np.where(ok, t, best)
    return best


def hit_distance_caps(origins, directions, bases, axes, heights, base_radii, slopes, t_min, closed):
    """Smallest t > t_min on the two end discs of closed cones (inf elsewhere, and where not ``closed``)."""
    oc = origins - bases
    d_a = dot(directions, axes)
    o_a = dot(oc, axes)
    best = np.full(len(oc), np.inf)
    crosses = closed & (np.abs(d_a) > 1e-12 * norm(directions))
    safe = np.where(crosses, d_a, 1.0)
    for s_cap, radius in ((0.0, base_radii), (heights, base_radii + slopes * heights)):
        # plane of the cap: height s_cap along the axis
        t = (s_cap - o_a) / safe
        w = oc + np.where(np.isfinite(t), t, 0.0)[:, None] * directions
        across = w - dot(w, axes)[:, None] * axes
        # the disc's inside test: distance from the axis at most the cap's radius
        ok = crosses & (t > t_min) & (dot(across, across) <= radius * radius)
        best = np.where(ok & (t < best), t, best)
    return best


class ConeGroup(PrimitiveGroup):
    """Open cones/cylinders from base (P, 3), radius r0 (P,), to apex (P, 3), radius r1 (P,); h > 0."""

    kind = "cone"

    def __init__(self, bases, base_radii, apexes, apex_radii, object_index, closed=None):
        self.bases = np.asarray(bases, dtype=np.float64).reshape(-1, 3)
        self.apexes = np.asarray(apexes, dtype=np.float64).reshape(-1, 3)
        self.base_radii = np.asarray(base_radii, dtype=np.float64).reshape(-1)
        self.apex_radii = np.asarray(apex_radii, dtype=np.float64).reshape(-1)
        self.object_index = np.asarray(object_index, dtype=np.int64).reshape(-1)
        axis = self.apexes - self.bases
        self.heights = norm(axis)
        self.axes = axis / self.heights[:, None]
        self.slopes = (self.apex_radii - self.base_radii) / self.heights
        self.closed = np.zeros(self.count, bool) if closed is None else np.asarray(closed, bool).reshape(-1)
        self.any_closed = bool(np.any(self.closed))

    def hit_distance(self, origins, directions, prims, t_min=0.0):
        # Quadric: the cone's quadratic, roots limited to the height range.
        p = prims
        with np.errstate(over="ignore"):  # a root beyond 1e308 is as good as none
            t = hit_distance_cone(origins, directions, self.bases[p], self.axes[p], self.heights[p],
                                  self.base_radii[p], self.slopes[p], t_min)
        if self.any_closed:  # the end caps of closed ones
            caps = hit_distance_caps(origins, directions, self.bases[p], self.axes[p], self.heights[p],
                                     self.base_radii[p], self.slopes[p], t_min, self.closed[p])
            t = np.minimum(t, caps)
        return t

    def normals(self, points, prims):
        # Outward normal: gradient of (distance from axis) - (r0 + k s), i.e. radial - k * axis.
        axis, slope = self.axes[prims], self.slopes[prims]
        w = points - self.bases[prims]
        radial = normalize(w - dot(w, axis)[:, None] * axis)  # zero only at a sharp apex
        n = normalize(radial - slope[:, None] * axis)
        if self.any_closed:
            # on a cap (closer to its plane than to the side): the cap's normal -a or +a
            s = dot(w, axis)
            h = self.heights[prims]
            off_side = np.abs(norm(w - s[:, None] * axis) - (self.base_radii[prims] + slope * s))
            off_side = off_side / np.sqrt(1.0 + slope * slope)
            closed = self.closed[prims]
            base_cap = closed & (np.abs(s) < off_side) & (np.abs(s) <= np.abs(h - s))
            apex_cap = closed & ~base_cap & (np.abs(h - s) < off_side)
            n = np.where(base_cap[:, None], -axis, np.where(apex_cap[:, None], axis, n))
        return n, n

    def edge_distance(self, points, directions, prims):
        # the nearer of: the rims (along the axis), and the side silhouette
        # (radius at that height minus the ray's closest approach to the axis)
        axis, base = self.axes[prims], self.bases[prims]
        h = dot(points - base, axis)
        to_rim = np.minimum(h, self.heights[prims] - h)
        across = cross(directions, axis)
        length = norm(across)
        with np.errstate(invalid="ignore", divide="ignore"):
            b = np.where(length > 1e-12, np.abs(dot(points - base, across)) / length, 0.0)
        radius = self.base_radii[prims] + self.slopes[prims] * h
        return np.maximum(0.0, np.minimum(to_rim, radius - b))

    def bounds(self):
        # Each end circle spans r sqrt(1 - a_i^2) about its centre along axis i.
        spread = np.sqrt(np.clip(1.0 - self.axes * self.axes, 0.0, None))
        ends_lo = [self.bases - self.base_radii[:, None] * spread, self.apexes - self.apex_radii[:, None] * spread]
        ends_hi = [self.bases + self.base_radii[:, None] * spread, self.apexes + self.apex_radii[:, None] * spread]
        return np.minimum(*ends_lo), np.maximum(*ends_hi)
