"""The worker processes, kept from one render to the next (``whitted.trace.render.worker_pool``):
each render's workers trace that render's scene, whatever they traced before, and a worker
that died does not break the next render."""

from __future__ import annotations

import os
import pickle
import time
from pathlib import Path

import numpy as np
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
    monkeypatch.setattr(r, "_scene_folder", lambda: str(tmp_path))
    written = []
    write = r._write_scene_file
    monkeypatch.setattr(r, "_write_scene_file", lambda *a: written.append(write(*a)) or written[-1])
    scene = small("mesh_torus.toml")
    expected = render(scene, workers=1).tobytes()
    r.worker_pool(2)
    while r.workers_starting():  # up before the render: its bundles go to them, not to this process
        time.sleep(0.05)
    assert render(scene, workers=2).tobytes() == expected
    assert len(written) == 1 and len(written[0].spans) > 10  # the scene's arrays went in the file, ...
    assert list(tmp_path.iterdir()) == []  # which went with the render


def test_a_full_memory_folder_sends_the_scene_through_the_temporary_folder(monkeypatch, tmp_path):
    monkeypatch.setattr(r, "INLINE_SCENE_BYTES", 0)
    monkeypatch.setattr(r, "_scene_folder", lambda: str(tmp_path / "full"))  # cannot be written in
    monkeypatch.setattr(r.tempfile, "tempdir", str(tmp_path))
    with r.scene_for_workers(r.TraceContext(small("mesh_torus.toml"))) as scene:
        assert isinstance(scene, r.SceneFile) and Path(scene.path).parent.parent == tmp_path
    assert list(tmp_path.iterdir()) == []


def test_a_scene_file_gives_the_prepared_scene_back_without_copying_its_arrays(tmp_path):
    ctx = r.TraceContext(small("mesh_torus.toml"))
    with r.scene_for_workers(ctx) as inline:
        assert isinstance(inline, bytes)  # a small scene travels with each bundle
    buffers = []
    head = pickle.dumps(ctx, protocol=5, buffer_callback=buffers.append)
    file = r._write_scene_file(str(tmp_path), head, buffers)
    assert all(a % 64 == 0 for a, _ in file.spans)
    loaded = file.load()
    groups = {g.kind: g for g in loaded.groups}
    original = {g.kind: g for g in ctx.groups}
    v0 = groups["triangle"].v0
    assert np.array_equal(v0, original["triangle"].v0) and not v0.flags.owndata  # a view of the mapping
    assert np.array_equal(loaded.intersector.tree[0], ctx.intersector.tree[0])
    before = Path(file.path).read_bytes()
    v0[:] = 0.0  # copy on write: the file (the other workers' scene) does not change
    assert Path(file.path).read_bytes() == before
    Path(file.path).unlink()  # removed while mapped, as at the end of a render: the arrays stay
    assert (v0 == 0.0).all() and np.array_equal(groups["triangle"].v1, original["triangle"].v1)
    plain = r._write_scene_file(str(tmp_path), pickle.dumps(["no arrays"], protocol=5), [])
    assert plain.load() == ["no arrays"]  # a big scene of Python objects only: the file holds its pickle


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

    def traced_here(ctx, rays):
        here.append(len(rays[0]))
        time.sleep(0.1)  # a slow machine's bundle: the workers (each loading the kernels) come up meanwhile
        return real(ctx, rays)

    monkeypatch.setattr(r, "_trace_bundle", traced_here)  # this process only: the workers import their own
    assert render(scene, workers=2).tobytes() == expected
    assert here  # the workers took a while to start: this process traced bundles meanwhile
    assert sum(here) < 48 * 48  # ... but not all: the workers took the rest
    here.clear()
    assert render(scene, workers=2).tobytes() == expected
    assert not here  # the workers are ready: they trace everything
