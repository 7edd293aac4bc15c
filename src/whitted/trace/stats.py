"""Counters for ``--stats``: rays by kind, intersection tests, where the time goes.

Lecture: "about 95% of the time in every ray tracer is spent computing
intersections" -- the counters let a student measure that claim.
"""

from __future__ import annotations

import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field

RAY_KINDS = ("eye", "shadow", "reflected", "transmitted")


@dataclass
class Stats:
    rays: Counter = field(default_factory=Counter)  # by kind
    tests: Counter = field(default_factory=Counter)  # ray-primitive tests by primitive kind
    events: Counter = field(default_factory=Counter)  # cut-offs: depth, weight, total internal reflection
    eye_hits: int = 0  # eye rays that hit something (the SPD benchmark counts them)
    intersect_seconds: float = 0.0
    total_seconds: float = 0.0

    @contextmanager
    def intersecting(self):
        """Time a block of intersection work."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.intersect_seconds += time.perf_counter() - start

    def merge(self, other: "Stats") -> None:
        self.rays.update(other.rays)
        self.tests.update(other.tests)
        self.events.update(other.events)
        self.eye_hits += other.eye_hits
        self.intersect_seconds += other.intersect_seconds
        self.total_seconds += other.total_seconds

    def as_dict(self) -> dict:
        return {
            "rays": {k: int(self.rays.get(k, 0)) for k in RAY_KINDS},
            "intersection_tests": {k: int(v) for k, v in sorted(self.tests.items())},
            "events": {k: int(v) for k, v in sorted(self.events.items())},
            "eye_hits": self.eye_hits,
            "intersect_seconds": self.intersect_seconds,
            "total_seconds": self.total_seconds,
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
        if self.events:
            lines.append("recursion stopped:")
            for k, v in sorted(self.events.items()):
                lines.append(f"  {k:<24} {v:>12,}")
        share = self.intersect_seconds / self.total_seconds if self.total_seconds else 0.0
        lines.append(
            f"time: {self.total_seconds:.3f} s total, {self.intersect_seconds:.3f} s in intersections "
            f"({100 * share:.1f}%), {self.total_seconds - self.intersect_seconds:.3f} s in shading and the rest"
        )
        if self.total_seconds:
            lines.append(f"rays per second: {total_rays / self.total_seconds:,.0f}")
        return "\n".join(lines)
