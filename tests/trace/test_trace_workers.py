"""The worker processes, kept from one render to the next (``whitted.trace.render.worker_pool``):
each render's workers trace that render's scene, whatever they traced before, and a worker
that died does not break the next render."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import whitted.trace.render as r
from whitted.scene.load import load_scene
from whitted.trace.render import render

ROOT = Path(__file__).resolve().parents[2]


def small(name: str, size: int = 48):
    scene = load_scene(ROOT / "reference_scenes" / name)
    scene.settings.width = scene.settings.height = size
    return scene


@pytest.fixture
def bundles(monkeypatch):
    monkeypatch.setattr(r, "RAYS_PER_BUNDLE", 256)  # several bundles of a small image, for two workers
    monkeypatch.setattr(r, "MIN_BUNDLE", 64)


def test_kept_workers_trace_each_renders_own_scene(bundles):
    a, b = small("whitted_1980.toml"), small("prim_sphere.toml")
    alone = {"a": render(a, workers=1).tobytes(), "b": render(b, workers=1).tobytes()}
    assert alone["a"] != alone["b"]
    pool = r.worker_pool(2)
    # a, b, then a again, on the same two workers: none traces the scene it kept from before
    for name, scene in (("a", a), ("b", b), ("a", a)):
        assert render(scene, workers=2).tobytes() == alone[name]
        assert r.worker_pool(2) is pool
    # an edit of the same scene between renders reaches the workers too
    a.settings.max_depth = 0
    assert render(a, workers=2).tobytes() == render(a, workers=1).tobytes() != alone["a"]


def test_a_big_scene_reaches_the_workers_in_a_file_that_is_removed(bundles, monkeypatch, tmp_path):
    monkeypatch.setattr(r, "INLINE_SCENE_BYTES", 0)  # every scene is "big"
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(r.tempfile, "tempdir", None)  # gettempdir() reads TMPDIR again
    scene = small("mesh_torus.toml")
    assert render(scene, workers=2).tobytes() == render(scene, workers=1).tobytes()
    assert list(tmp_path.iterdir()) == []  # the scene's file went with the render


def test_a_dead_worker_does_not_break_the_next_render(bundles):
    scene = small("prim_sphere.toml")
    expected = render(scene, workers=1).tobytes()
    assert render(scene, workers=2).tobytes() == expected
    pool = r.worker_pool(2)
    with pytest.raises(r.BrokenProcessPool):
        pool.submit(os._exit, 3).result()  # a worker dies (as one killed by the system would)
    assert render(scene, workers=2).tobytes() == expected  # new workers
    assert r.worker_pool(2) is not pool


def test_while_new_workers_start_this_process_traces_the_last_bundles(bundles, monkeypatch):
    scene = small("whitted_1980.toml")
    expected = render(scene, workers=1).tobytes()
    if r._pool is not None:  # new workers for this render
        r._pool.pool.shutdown(wait=True)
        r._pool = None
    here = []
    real = r._trace_bundle

    def traced_here(ctx, origins, directions, keys):
        here.append(len(origins))
        return real(ctx, origins, directions, keys)

    monkeypatch.setattr(r, "_trace_bundle", traced_here)  # this process only: the workers import their own
    assert render(scene, workers=2).tobytes() == expected
    assert here  # the workers took a while to start: this process traced bundles meanwhile
    assert sum(here) < 48 * 48  # ... but not all: the workers took the rest
    here.clear()
    assert render(scene, workers=2).tobytes() == expected
    assert not here  # the workers are ready: they trace everything
