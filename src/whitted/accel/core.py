"""What every acceleration structure shares (lecture: "Efficiency Considerations").

An acceleration structure answers the same two questions as brute force
(:mod:`whitted.accel.brute_force`) -- the first hit of each ray, and whether
anything blocks each feeler -- but tests each ray only against the
primitives it cannot rule out.  The work splits the same way in every
structure:

* **traversal** finds candidate *(ray, primitive) pairs*: the primitives in
  the bounding volumes, nodes or cells that a ray passes through;
* the pairs go to the primitive groups' own pairwise routine
  (:meth:`~whitted.geometry.base.PrimitiveGroup.hit_distance`), the very
  code brute force calls, so a pair gives the same bits either way;
* :class:`Nearest` keeps, for every ray, the nearest hit so far, and the
  traversal prunes whatever lies beyond it ("check for intersections with
  closer objects first").

Same image as brute force, pixel for pixel
------------------------------------------
Brute force keeps, per ray, the smallest t, then the lowest group, then the
lowest primitive.  Here every primitive has one number, ``gid`` (group
offset + index in its group), ordered the same way, and :class:`Nearest`
keeps the smallest (t, gid).  Culling must never throw away a pair that
would have won, in spite of rounding: every primitive's box is padded by a
small margin (:data:`PAD_RELATIVE` of its size), so a primitive's computed
hit point always lies well inside the boxes and cells that hold it, and a
node is pruned only when it starts *strictly* beyond the nearest hit.
Unbounded primitives (planes) are kept out of the structures, in a list
that every ray is tested against.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from whitted.accel.brute_force import Hits
from whitted.geometry.base import PrimitiveGroup
from whitted.trace.stats import Stats

NO_HIT = np.iinfo(np.int64).max  # the gid of "nothing hit yet": loses every comparison
PAD_RELATIVE = 1e-6  # primitive boxes grow by this fraction of their size ...
PAD_ABSOLUTE = 1e-9  # ... plus this fraction of their distance from the origin
PAIRS_PER_CHUNK = 1 << 19  # candidate pairs tested in one numpy call, at most


def inverse_directions(directions: np.ndarray) -> np.ndarray:
    """1 / d per component (+-inf where a component is 0), computed once per bundle."""
    with np.errstate(divide="ignore"):
        return 1.0 / directions


def ray_box(origins: np.ndarray, inv: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """The slab test (lecture: "Ray / Box Intersections") with precomputed 1/d.

    origins and inv are (..., 3), boxes lo/hi broadcast against them.
    Returns (t_near, t_far); the ray meets the box where t_near <= t_far and
    t_far >= 0.  A ray lying exactly in a slab's plane (0 * inf = NaN) is
    treated as inside that slab, so the test never misses a box the ray
    touches: it is conservative, which is all culling needs.
    """
    with np.errstate(invalid="ignore"):
        t0 = (lo - origins) * inv
        t1 = (hi - origins) * inv
        near = np.minimum(t0, t1)  # NaN stays NaN here ...
        far = np.maximum(t0, t1)
    # ... and fmax/fmin skip it: that slab does not constrain the ray.
    t_near = np.fmax(np.fmax(near[..., 0], near[..., 1]), near[..., 2])
    t_far = np.fmin(np.fmin(far[..., 0], far[..., 1]), far[..., 2])
    return t_near, t_far


def surface_area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Surface area of boxes (..., 3); 4 x the mean area they show a random ray (Cauchy)."""
    e = np.maximum(hi - lo, 0.0)
    return 2.0 * (e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0])


def expand_ranges(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For ranges [start, start + count): (which range, position) of every element, flattened."""
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    return owner, np.arange(total) - first[owner] + starts[owner]


class PrimitiveTable:
    """All primitives of all groups under one numbering, ``gid``, in brute
    force's tie order (group, then primitive), with their padded boxes."""

    def __init__(self, groups: list[PrimitiveGroup]):
        self.groups = groups
        counts = np.array([g.count for g in groups], dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.count = int(self.offsets[-1])
        if self.count:
            bounds = [g.bounds() for g in groups]
            lo = np.concatenate([b[0] for b in bounds]).astype(np.float64)
            hi = np.concatenate([b[1] for b in bounds]).astype(np.float64)
            self.object_index = np.concatenate([g.object_index for g in groups]).astype(np.int64)
        else:
            lo = hi = np.zeros((0, 3))
            self.object_index = np.zeros(0, dtype=np.int64)
        finite = np.all(np.isfinite(lo) & np.isfinite(hi), axis=1)
        self.bounded = np.flatnonzero(finite)  # go into the structure
        self.unbounded = np.flatnonzero(~finite)  # planes: tested by every ray
        size = np.where(finite, np.max(hi - lo, axis=1, initial=0.0), 0.0)
        reach = np.where(finite, np.max(np.maximum(np.abs(lo), np.abs(hi)), axis=1, initial=0.0), 0.0)
        pad = (PAD_RELATIVE * size + PAD_ABSOLUTE * reach + 1e-300)[:, None]
        self.lo = np.where(finite[:, None], lo - pad, lo)
        self.hi = np.where(finite[:, None], hi + pad, hi)
        # group of every gid, for splitting pairs by kind
        self.group_of = np.repeat(np.arange(len(groups)), counts)

    def scene_box(self, gids: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Box around the (bounded) primitives gids (default: all bounded ones)."""
        gids = self.bounded if gids is None else gids
        if len(gids) == 0:
            return np.zeros(3), np.zeros(3)
        return self.lo[gids].min(axis=0), self.hi[gids].max(axis=0)

    def hit_distance(self, origins, directions, rays, gids, t_min, stats: Stats | None) -> np.ndarray:
        """t of every pair (ray rays[k], primitive gids[k]), by the groups' own routine."""
        t = np.empty(len(rays))
        if len(rays) == 0:
            return t
        if len(self.groups) == 1:
            parts = [(0, None)]  # all pairs in the one group
        else:
            g_of = self.group_of[gids]
            parts = [(g, np.flatnonzero(g_of == g)) for g in np.unique(g_of)]
        for g, pos in parts:
            group = self.groups[g]
            m = len(rays) if pos is None else len(pos)
            for start in range(0, m, PAIRS_PER_CHUNK):  # chunks of pairs: bounded memory
                p = slice(start, min(m, start + PAIRS_PER_CHUNK))
                if pos is not None:
                    p = pos[p]
                r = rays[p]
                t[p] = group.hit_distance(origins[r], directions[r], gids[p] - self.offsets[g], t_min)
            if stats is not None:
                stats.tests[group.kind] += m
        return t

    def nearest_in_lists(self, origins, directions, rows, starts, counts, prims, t_min, stats):
        """For each ray rows[i], the nearest of the primitives prims[starts[i] :
        starts[i] + counts[i]] (a leaf, a cell, an object): (t, gid) per ray,
        inf / NO_HIT where none is hit.  Ties go to the lowest gid.  The pairs
        are made and tested in chunks of about PAIRS_PER_CHUNK."""
        t_best = np.full(len(rows), np.inf)
        g_best = np.full(len(rows), NO_HIT, dtype=np.int64)
        cum = np.cumsum(counts)
        total = int(cum[-1]) if len(cum) else 0
        edges = np.unique(np.r_[0, np.searchsorted(cum, np.arange(PAIRS_PER_CHUNK, total, PAIRS_PER_CHUNK)),
                                len(rows)])
        for a, b in zip(edges[:-1], edges[1:]):  # chunks of rays, each with its whole list
            c = counts[a:b]
            owner, pos = expand_ranges(starts[a:b], c)
            gids = prims[pos]
            t = self.hit_distance(origins, directions, rows[a:b][owner], gids, t_min, stats)
            first = np.cumsum(c) - c
            nonempty = c > 0
            seg = first[nonempty]
            # the smallest t of each list, then the lowest gid among the lists' entries at that t
            t_min_seg = np.minimum.reduceat(t, seg)
            at_min = t == np.repeat(t_min_seg, c[nonempty])
            g_min_seg = np.minimum.reduceat(np.where(at_min, gids, NO_HIT), seg)
            idx = np.arange(a, b)[nonempty]
            t_best[idx] = t_min_seg
            g_best[idx] = np.where(np.isfinite(t_min_seg), g_min_seg, NO_HIT)
        return t_best, g_best

    def hits(self, nearest: "Nearest") -> Hits:
        """The brute-force answer format from the nearest (t, gid) of each ray."""
        hit = nearest.gid != NO_HIT
        gid = np.where(hit, nearest.gid, 0)
        group = np.where(hit, self.group_of[gid] if self.count else 0, -1)
        prim = np.where(hit, gid - self.offsets[np.maximum(group, 0)], -1)
        obj = np.where(hit, self.object_index[gid] if self.count else 0, -1)
        return Hits(np.where(hit, nearest.t, np.inf), group, prim, obj)

    @property
    def nbytes(self) -> int:
        return self.lo.nbytes + self.hi.nbytes


class Nearest:
    """The nearest hit so far of each ray of a bundle: t and gid (smallest
    (t, gid) wins, as in brute force)."""

    def __init__(self, n: int):
        self.t = np.full(n, np.inf)
        self.gid = np.full(n, NO_HIT, dtype=np.int64)

    def offer(self, rays: np.ndarray, t: np.ndarray, gids: np.ndarray) -> None:
        """Candidate hits (ray, t, gid); a ray may appear many times."""
        keep = np.isfinite(t) & (t <= self.t[rays])
        if not keep.any():
            return
        rays, t, gids = rays[keep], t[keep], gids[keep]
        before = self.t[rays]
        np.minimum.at(self.t, rays, t)
        now = self.t[rays]
        self.gid[rays[now < before]] = NO_HIT  # a nearer t: the old gid no longer counts
        tie = t == now
        np.minimum.at(self.gid, rays[tie], gids[tie])


@dataclass
class Bundle:
    """The rays of one call, with what every traversal needs."""

    origins: np.ndarray
    directions: np.ndarray
    inv: np.ndarray
    t_min: float

    @classmethod
    def of(cls, origins, directions, t_min=0.0) -> "Bundle":
        return cls(origins, directions, inverse_directions(directions), t_min)


class Accelerated:
    """Base of the acceleration structures: the shared first_hit / any_hit.

    A subclass builds its structure in ``build()`` over ``self.table`` and
    implements ``nearest(bundle, rays, best, stats)`` (lower ``best`` for the
    rays ``rays``) and ``blocked(bundle, rays, t_max, stats)`` (the gid of a
    primitive hit before t_max, or NO_HIT).  This class adds the unbounded
    primitives, object coherency and the statistics.

    Object coherency (lecture: "if ... the previous (adjacent pixel) ray hit
    one of them, then it makes sense to check intersections with the object
    first"), for ray bundles: every ``COHERENCE_STRIDE``-th ray of a bundle
    leads; the rays after it first test the primitive the leader hit
    (``hit_cache``) or was blocked by (``shadow_cache``), which bounds their
    search from the start or ends it.  The answers do not change, only the
    number of tests.
    """

    name = "accelerated"
    COHERENCE_STRIDE = 4

    def __init__(self, groups: list[PrimitiveGroup], shadow_cache: bool = False, hit_cache: bool = False):
        start = time.perf_counter()
        self.groups = groups
        self.table = PrimitiveTable(groups)
        self.shadow_cache = shadow_cache
        self.hit_cache = hit_cache
        self.build()
        self.build_seconds = time.perf_counter() - start

    # -- for subclasses -------------------------------------------------
    def build(self) -> None:
        raise NotImplementedError

    def nearest(self, bundle: Bundle, rays: np.ndarray, best: Nearest, stats: Stats | None) -> None:
        raise NotImplementedError

    def blocked(self, bundle: Bundle, rays: np.ndarray, t_max: np.ndarray, stats: Stats | None) -> np.ndarray:
        raise NotImplementedError

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the structure (arrays), for ``--stats``."""
        return self.table.nbytes

    def describe(self) -> str:
        """One line about the built structure (shape, resolution ...)."""
        return f"{self.table.count} primitives"

    # -- shared ---------------------------------------------------------
    def _note(self, stats: Stats | None) -> None:
        if stats is not None:
            stats.note_structure(self.name, self.build_seconds, self.memory_bytes)

    def _test_unbounded(self, bundle, rays, best: Nearest, stats) -> None:
        u = self.table.unbounded
        if len(u) and len(rays):
            r = np.repeat(rays, len(u))
            g = np.tile(u, len(rays))
            best.offer(r, self.table.hit_distance(bundle.origins, bundle.directions, r, g, bundle.t_min, stats), g)

    def _leaders(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Leading rays, following rays, and the leader of each follower."""
        index = np.arange(n)
        lead = index % self.COHERENCE_STRIDE == 0
        followers = index[~lead]
        return index[lead], followers, followers - followers % self.COHERENCE_STRIDE

    def _try_cached(self, bundle, rays, cached_gid, stats):
        """Test each ray against one cached primitive; returns (rays with a cache, t)."""
        has = cached_gid != NO_HIT
        rays, gids = rays[has], cached_gid[has]
        t = self.table.hit_distance(bundle.origins, bundle.directions, rays, gids, bundle.t_min, stats)
        if stats is not None:
            stats.traversal["cache tests"] += len(rays)
        return rays, gids, t

    def first_hit(self, origins: np.ndarray, directions: np.ndarray, stats: Stats | None = None,
                  t_min: float = 0.0) -> Hits:
        """Lecture: "q = first point of intersection"; the same answer as brute force."""
        self._note(stats)
        n = len(origins)
        bundle = Bundle.of(origins, directions, t_min)
        best = Nearest(n)
        all_rays = np.arange(n)
        self._test_unbounded(bundle, all_rays, best, stats)
        if self.table.count and len(self.table.bounded):
            if self.hit_cache and n > 1:
                leaders, followers, leader_of = self._leaders(n)
                self.nearest(bundle, leaders, best, stats)
                rays, gids, t = self._try_cached(bundle, followers, best.gid[leader_of], stats)
                best.offer(rays, t, gids)
                if stats is not None:
                    stats.traversal["cache hits"] += int(np.count_nonzero(np.isfinite(t)))
                self.nearest(bundle, followers, best, stats)
            else:
                self.nearest(bundle, all_rays, best, stats)
        return self.table.hits(best)

    def any_hit(self, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray,
                stats: Stats | None = None) -> np.ndarray:
        """Lecture: the shadow feeler; the object blocking each ray before
        t_max (-1 where nothing does).  A ray stops at the first blocker found,
        which need not be brute force's, but blocked or not is the same."""
        self._note(stats)
        n = len(origins)
        bundle = Bundle.of(origins, directions, 0.0)
        t_max = np.asarray(t_max, dtype=np.float64)
        blocker = np.full(n, NO_HIT, dtype=np.int64)
        open_ = np.arange(n)
        u = self.table.unbounded
        if len(u) and n:
            r, g = np.repeat(open_, len(u)), np.tile(u, n)
            t = self.table.hit_distance(origins, directions, r, g, 0.0, stats)
            hit = t < t_max[r]
            blocker[r[hit]] = g[hit]
            open_ = open_[blocker[open_] == NO_HIT]
        if len(self.table.bounded) and len(open_):
            if self.shadow_cache and len(open_) > 1:
                leaders, followers, leader_of = self._leaders(len(open_))
                lead_rays = open_[leaders]
                blocker[lead_rays] = self.blocked(bundle, lead_rays, t_max, stats)
                follow_rays = open_[followers]
                rays, gids, t = self._try_cached(bundle, follow_rays, blocker[open_[leader_of]], stats)
                hit = t < t_max[rays]
                blocker[rays[hit]] = gids[hit]
                if stats is not None:
                    stats.traversal["cache hits"] += int(np.count_nonzero(hit))
                rest = follow_rays[blocker[follow_rays] == NO_HIT]
                blocker[rest] = self.blocked(bundle, rest, t_max, stats)
            else:
                blocker[open_] = self.blocked(bundle, open_, t_max, stats)
        out = np.full(n, -1, dtype=np.int64)
        found = blocker != NO_HIT
        out[found] = self.table.object_index[blocker[found]]
        return out
