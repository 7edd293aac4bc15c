"""Bundles traced side by side in threads of one process (``whitted.trace.render.bundle_threads``):
the same bytes and the same counters as one bundle after another, and one bundle at a time
wherever a query or a listener keeps state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import whitted.trace.render as r
from whitted import kernels
from whitted.accel.instances import ResolvingIntersector
from whitted.scene.load import load_scene
from whitted.stats import Stats
from whitted.trace.explain import RayTreeRecorder
from whitted.trace.tracer import TraceContext

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def small_bundles(monkeypatch):
    monkeypatch.setattr(r, "THREAD_BUNDLE", 256)  # several bundles of a small image, for two threads
    monkeypatch.setattr(kernels, "threads", lambda: 2)  # two threads, whatever this machine has


def scene(name: str, size: int = 40, **settings):
    s = load_scene(ROOT / "reference_scenes" / name)
    s.settings.width = s.settings.height = size
    for key, value in settings.items():
        setattr(s.settings, key, value)
    return s


REAL, IN_THREADS = r.bundle_threads, r._in_threads


def traced(s, threads: int, monkeypatch) -> tuple[bytes, dict, list]:
    """The image's bytes, the counters of --stats, and the bundles handed to threads."""
    seen = []

    def spy(ctx, n, bundles, rays):
        seen.append(len(bundles))
        yield from IN_THREADS(ctx, n, bundles, rays)

    monkeypatch.setattr(r, "_in_threads", spy)
    monkeypatch.setattr(r, "bundle_threads", REAL if threads > 1 else lambda ctx: 1)
    stats = Stats()
    image = r.render(s, stats=stats)
    counters = {k: v for k, v in stats.as_dict().items() if not k.endswith("seconds")}
    return image.tobytes(), counters, seen


@pytest.mark.parametrize("name, settings", [
    ("spd/balls_s1.nff", {"accel": "compiled"}), ("whitted_1980.toml", {"accel": "none"}),
    ("shadows.toml", {"accel": "compiled", "soft_shadows": "sampled"}), ("physical.toml", {"accel": "compiled"}),
    ("spots.toml", {"accel": "compiled"}), ("textures.toml", {"accel": "compiled"})])
def test_threads_give_the_bytes_and_counters_of_one_bundle_after_another(name, settings, small_bundles, monkeypatch):
    s = scene(name, **settings)
    ctx = TraceContext(s)
    if ctx.intersector.name == "compiled" and not kernels.threadsafe_layer():
        pytest.skip("numba's threading layer here (workqueue) lets one thread at a time start the compiled walk")
    assert r.bundle_threads(ctx) == 2
    alone, alone_counts, none_threaded = traced(s, 1, monkeypatch)
    together, together_counts, threaded = traced(s, 2, monkeypatch)
    assert not none_threaded and threaded and threaded[0] >= 4  # the second render did use the threads
    assert together == alone
    assert together_counts == alone_counts


def test_one_bundle_at_a_time_where_state_is_kept(small_bundles):
    s = scene("whitted_1980.toml", accel="none")
    ctx = TraceContext(s)
    assert r.bundle_threads(ctx) == 2  # brute force: its queries change nothing it holds
    ctx.intersector = ResolvingIntersector(ctx.intersector, ctx.groups)  # keeps state per query
    assert r.bundle_threads(ctx) == 1
    ctx = TraceContext(s, recorder=RayTreeRecorder(s, ctx.background))  # explain's: follows the rays in order
    assert r.bundle_threads(ctx) == 1
    stats = Stats()
    stats.tests_per_ray = np.zeros(s.settings.width * s.settings.height, dtype=np.int64)
    assert r.bundle_threads(TraceContext(s, stats)) == 1
