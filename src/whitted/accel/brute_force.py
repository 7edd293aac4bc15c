"""No acceleration: every ray against every object (``--accel none``).

Lecture: "q = first point of intersection" found the plain way, by testing a
ray against every primitive and keeping the nearest; and the shadow feeler's
shortcut: "once we've found that the feeler intersects any object that is
closer than the light source ... the point is in shadow".  Work is done on
(ray, primitive) pairs in chunks, so memory stays bounded however many
primitives there are.
"""

from __future__ import annotations

import numpy as np

from whitted.accel.interface import PAIRS_PER_CHUNK, Hits, Query
from whitted.geometry.base import PrimitiveGroup


class BruteForce:
    """Intersector that pairs every ray with every primitive."""

    name = "none"
    build_seconds = 0.0
    memory_bytes = 0
    concurrent = True  # its queries change nothing it holds: bundles may call it from several threads

    def __init__(self, groups: list[PrimitiveGroup]):
        self.groups = groups

    def describe(self) -> str:
        return f"{sum(g.count for g in self.groups)} primitives, no structure"

    def _each_chunk(self, group: PrimitiveGroup, n_rays: int):
        """Ray ranges [start, stop) small enough that rays x primitives fits a chunk."""
        step = max(1, PAIRS_PER_CHUNK // max(group.count, 1))
        for start in range(0, n_rays, step):  # chunks of rays, not single rays
            yield start, min(n_rays, start + step)

    def _nearest_in_group(self, group, query: Query):
        """Nearest t and primitive of each ray among the group's primitives."""
        n, p = len(query), group.count
        origins, directions = query.origins, query.directions
        best_t = np.full(n, np.inf)
        best_prim = np.full(n, -1)
        for start, stop in self._each_chunk(group, n):
            m = stop - start
            o = np.repeat(origins[start:stop], p, axis=0)
            d = np.repeat(directions[start:stop], p, axis=0)
            prims = np.tile(np.arange(p), m)
            t = group.hit_distance(o, d, prims, query.t_min).reshape(m, p)
            k = np.argmin(t, axis=1)
            best_t[start:stop] = t[np.arange(m), k]
            best_prim[start:stop] = np.where(np.isfinite(best_t[start:stop]), k, -1)
        query.count_tests(group.kind, per_ray=p)
        return best_t, best_prim

    def first_hit(self, query: Query) -> Hits:
        """Lecture: "q = first point of intersection with an object's surface"."""
        if query.stats is not None:
            query.stats.note_structure(self.name, 0.0, 0)
        hits = Hits.none(len(query))
        for g, group in enumerate(self.groups):
            t, prim = self._nearest_in_group(group, query)
            closer = t < hits.t
            hits.t[closer] = t[closer]
            hits.group[closer] = g
            hits.prim[closer] = prim[closer]
            hits.obj[closer] = group.object_index[prim[closer]]
        return hits

    def any_hit(self, query: Query) -> np.ndarray:
        """Lecture: the shadow feeler.  Returns, per ray, a scene object that
        blocks it before ``t_max`` (-1 where nothing does).  Rays already
        blocked are not tested against later groups."""
        if query.stats is not None:
            query.stats.note_structure(self.name, 0.0, 0)
        blocker = np.full(len(query), -1)
        for group in self.groups:
            open_ = np.flatnonzero(blocker < 0)
            if len(open_) == 0:
                break
            t, prim = self._nearest_in_group(group, query.rows(open_))
            blocked = t < query.t_max[open_]
            blocker[open_[blocked]] = group.object_index[prim[blocked]]
        return blocker
