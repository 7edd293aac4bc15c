"""Counters for ``--stats``: rays by kind, intersection tests, where the time goes.

Lecture: "about 95% of the time in every ray tracer is spent computing
intersections" -- the counters let a student measure that claim.
"""

from __future__ import annotations

import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

RAY_KINDS = ("eye", "shadow", "reflected", "transmitted")


@dataclass
class Stats:
    rays: Counter = field(default_factory=Counter)  # by kind
    tests: Counter = field(default_factory=Counter)  # ray-primitive tests by primitive kind
    events: Counter = field(default_factory=Counter)  # cut-offs: depth, weight, total internal reflection
    eye_hits: int = 0  # eye rays that hit something (the SPD benchmark counts them)
    feeler_tests: int = 0  # tests made by any-hit shadow feelers
    compare_feelers: bool = False  # also count what closest-hit feelers would cost (slower)
    closest_feeler_tests: int = 0
    intersect_seconds: float = 0.0  # summed over worker processes
    busy_seconds: float = 0.0  # time tracing, summed over worker processes
    total_seconds: float = 0.0  # wall-clock time of the render
    # the acceleration structure (whitted.accel): its name, build time and size, and
    # its traversal counters: "bounding volume tests", "nodes visited", "cells
    # visited", "empty cells", "cache tests", "cache hits"
    accel: str = ""
    build_seconds: float = 0.0
    accel_bytes: int = 0
    traversal: Counter = field(default_factory=Counter)
    # set to np.zeros(N) to count the tests of each ray of one N-ray query
    # (whitted.accel.interface.Query.count_tests; the lectures' per-pixel maps)
    tests_per_ray: np.ndarray | None = None

    @contextmanager
    def intersecting(self):
        """Time a block of intersection work."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.intersect_seconds += time.perf_counter() - start

    def note_structure(self, name: str, build_seconds: float, nbytes: int) -> None:
        """Record which acceleration structure traced the rays, its build time and size."""
        self.accel, self.build_seconds, self.accel_bytes = name, build_seconds, nbytes

    def merge(self, other: "Stats") -> None:
        self.rays.update(other.rays)
        self.tests.update(other.tests)
        self.events.update(other.events)
        self.eye_hits += other.eye_hits
        self.feeler_tests += other.feeler_tests
        self.closest_feeler_tests += other.closest_feeler_tests
        self.intersect_seconds += other.intersect_seconds
        self.busy_seconds += other.busy_seconds
        self.total_seconds += other.total_seconds
        self.traversal.update(other.traversal)
        self.accel = self.accel or other.accel
        self.build_seconds = max(self.build_seconds, other.build_seconds)
        self.accel_bytes = max(self.accel_bytes, other.accel_bytes)

    def as_dict(self) -> dict:
        return {
            "rays": {k: int(self.rays.get(k, 0)) for k in RAY_KINDS},
            "intersection_tests": {k: int(v) for k, v in sorted(self.tests.items())},
            "events": {k: int(v) for k, v in sorted(self.events.items())},
            "eye_hits": self.eye_hits,
            "feeler_tests": self.feeler_tests,
            "closest_feeler_tests": self.closest_feeler_tests if self.compare_feelers else None,
            "intersect_seconds": self.intersect_seconds,
            "busy_seconds": self.busy_seconds,
            "total_seconds": self.total_seconds,
            "accel": self.accel,
            "build_seconds": self.build_seconds,
            "accel_bytes": self.accel_bytes,
            "traversal": {k: int(v) for k, v in sorted(self.traversal.items())},
        }

    def report(self) -> str:
        """The table printed by ``--stats``."""
        total_rays = sum(self.rays.get(k, 0) for k in RAY_KINDS)
        lines = ["rays by kind:"]
        for k in RAY_KINDS:
            lines.append(f"  {k:<12} {self.rays.get(k, 0):>12,}")
            if k == "eye":
                lines.append(f"    {'that hit':<10} {self.eye_hits:>12,}")
        lines.append(f"  {'total':<12} {total_rays:>12,}")
        tests = sum(self.tests.values())
        lines.append("intersection tests (ray-primitive pairs):")
        for k, v in sorted(self.tests.items()):
            lines.append(f"  {k:<12} {v:>12,}")
        lines.append(f"  {'total':<12} {tests:>12,}" + (f"   ({tests / total_rays:.1f} per ray)" if total_rays else ""))
        if self.compare_feelers and self.closest_feeler_tests:
            saved = 1.0 - self.feeler_tests / self.closest_feeler_tests
            lines.append(f"shadow feelers: {self.feeler_tests:,} tests stopping at the first blocker, "
                         f"{self.closest_feeler_tests:,} to find the closest ({100 * saved:.1f}% saved)")
        if self.accel:
            lines.append(f"acceleration structure: {self.accel}, built in {self.build_seconds:.3f} s, "
                         f"{self.accel_bytes / 2**20:.2f} MiB")
            per = (lambda v: f"   ({v / total_rays:.2f} per ray)") if total_rays else (lambda v: "")
            lines.append(f"  {'object tests':<24} {tests:>12,}" + per(tests))
            for k in ("bounding volume tests", "nodes visited", "cells visited", "empty cells",
                      "cache tests", "cache hits"):
                if k in self.traversal:
                    lines.append(f"  {k:<24} {self.traversal[k]:>12,}" + per(self.traversal[k]))
            lines.append(f"  {'trace time':<24} {self.intersect_seconds:>12.3f} s in intersections")
        if self.events:
            lines.append("recursion stopped:")
            for k, v in sorted(self.events.items()):
                lines.append(f"  {k:<24} {v:>12,}")
        busy = self.busy_seconds or self.total_seconds
        share = self.intersect_seconds / busy if busy else 0.0
        lines.append(
            f"time: {self.total_seconds:.3f} s wall clock; of {busy:.3f} s spent tracing (all workers and threads), "
            f"{self.intersect_seconds:.3f} s in intersection tests ({100 * share:.1f}%), "
            f"{busy - self.intersect_seconds:.3f} s in shading and the rest"
        )
        if self.total_seconds:
            lines.append(f"rays per second: {total_rays / self.total_seconds:,.0f}")
        return "\n".join(lines)
