"""The compiled engine (whitted.accel.engine): the brute-force image, to the bit.

* every reference scene and SPD file under every setting of the golden table
  (tests/trace/golden.py: the numpy tracer's bytes before the restructuring,
  under this CPU's numpy math) renders with the engine to the same bytes and
  ray counts;
* on random rays, first hits (t, group, primitive, object) and blocked-or-not
  equal brute force's for every kind of primitive the walk knows, both sphere
  tests and both polygon tests;
* the binned-SAH build holds every primitive once, boxes nest;
* a routine replaced by an unmarked version (a student's) sends the tracer
  down the numpy path, which calls it; so does WHITTED_ENGINE=numpy, and
  numba missing (a notice, same images).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from whitted import accel, kernels
from whitted.accel import make_intersector
from whitted.accel.brute_force import BruteForce
from whitted.accel.interface import Query
from whitted.geometry.build import compile_shapes
from whitted.scene.load import load_scene

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "trace"))
import golden  # noqa: E402

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason=kernels.REASON)
GOLDEN = golden.golden_table()
FILES = golden.table_scenes()
SAME = ("sha256", "rays", "events", "eye_hits", "mean")  # the counters of tests and nodes are the structure's own


def _engine(groups):
    from whitted.accel.engine import CompiledBVH

    engine = make_intersector("compiled", groups)
    assert isinstance(engine, CompiledBVH), "the compiled engine did not take the scene"
    return engine


@needs_numba
@pytest.mark.parametrize("name", FILES)
def test_engine_renders_the_golden_bytes(name, monkeypatch):
    monkeypatch.delenv("WHITTED_ENGINE", raising=False)
    if GOLDEN is None:
        pytest.skip(golden.no_table_reason())
    folder, file = name.split("/")
    if folder == "spd":
        if not golden.SPD.is_dir():
            pytest.skip(f"the SPD scenes are not at {golden.SPD}")
        path = golden.SPD / file
    else:
        path = ROOT / folder / file
    wrong = []
    for key, expected in GOLDEN.items():
        scene_name, variant = key.split(":")
        changes = golden.VARIANTS[variant][0]
        if scene_name != name or "accel" in changes:
            continue
        if path.stem in golden.BIG:  # the table renders these with --accel bvh: the engine stands in for it
            monkeypatch.setitem(accel.INTERSECTORS, "bvh", accel.compiled_or_numpy)
        got = golden.render_summary(path, variant)
        diff = {k: (got[k], expected[k]) for k in SAME if got[k] != expected[k]}
        if diff:
            wrong.append(f"{key}: {diff}")
    assert not wrong, "\n".join(wrong)


def _random_rays(rng, n, lo, hi):
    origins = rng.uniform(lo - 1.0, hi + 1.0, (n, 3))
    targets = rng.uniform(lo, hi, (n, 3))
    d = targets - origins
    d /= np.linalg.norm(d, axis=1)[:, None]
    # some axis-parallel rays and rays in a slab's plane: the conservative slab test
    d[:8] = np.eye(3)[np.arange(8) % 3] * np.where(np.arange(8) % 2, 1.0, -1.0)[:, None]
    return origins, d


SCENES = ["prim_sphere.toml", "prim_triangle.toml", "prim_plane.toml", "prim_polygon.toml", "prim_patch.toml",
          "mesh_torus.toml", "whitted_1980.toml", "shadows.toml"]


@needs_numba
@pytest.mark.parametrize("scene_file", SCENES)
@pytest.mark.parametrize("tests", [("quadratic", "crossing"), ("geometric", "angle_sum")])
def test_engine_first_and_any_hit_equal_brute_force(scene_file, tests):
    scene = load_scene(ROOT / "reference_scenes" / scene_file)
    groups = compile_shapes(scene.objects, sphere_test=tests[0], polygon_test=tests[1])
    engine, brute = _engine(groups), BruteForce(groups)
    lo = np.min([g.bounds()[0][np.isfinite(g.bounds()[0]).all(axis=1)].min(axis=0, initial=-2.0) for g in groups], axis=0)
    hi = np.max([g.bounds()[1][np.isfinite(g.bounds()[1]).all(axis=1)].max(axis=0, initial=2.0) for g in groups], axis=0)
    rng = np.random.default_rng(7)
    o, d = _random_rays(rng, 3000, np.maximum(lo, -20), np.minimum(hi, 20))
    for t_min in (0.0, 0.5):
        a, b = brute.first_hit(Query(o, d, t_min=t_min)), engine.first_hit(Query(o, d, t_min=t_min))
        assert a.mask.any()
        for field in ("t", "group", "prim", "obj"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
    hits = brute.first_hit(Query(o, d))
    t_max = np.where(hits.mask, hits.t * rng.uniform(0.2, 1.2, len(o)), rng.uniform(0.1, 30.0, len(o)))
    blocked_a = brute.any_hit(Query(o, d, t_max=t_max)) >= 0
    blocked_b = engine.any_hit(Query(o, d, t_max=t_max)) >= 0
    assert blocked_a.any() and not blocked_a.all()
    assert np.array_equal(blocked_a, blocked_b)


@needs_numba
def test_binned_build_holds_every_primitive_once_and_boxes_nest():
    from whitted.accel.engine.build import build_flat_bvh

    rng = np.random.default_rng(3)
    centre = rng.uniform(-10, 10, (5000, 3))
    centre[:50] = 1.0  # coincident primitives must still split (halving)
    size = rng.uniform(0.01, 0.5, (5000, 1))
    lo, hi = centre - size, centre + size
    node_lo, node_hi, first, count, order, depth = build_flat_bvh(lo, hi)
    assert np.array_equal(np.sort(order), np.arange(5000))
    leaves = np.flatnonzero(count > 0)
    assert count[leaves].sum() == 5000 and count.max() <= 8
    for leaf in leaves:  # each leaf's box holds its primitives
        p = order[first[leaf]: first[leaf] + count[leaf]]
        assert np.all(node_lo[leaf] <= lo[p]) and np.all(hi[p] <= node_hi[leaf])
    inner = np.flatnonzero(count == 0)
    for child in (first[inner], first[inner] + 1):  # children nest in their parents
        assert np.all(node_lo[inner] <= node_lo[child]) and np.all(node_hi[child] <= node_hi[inner])
    assert depth < 40


@needs_numba
def test_a_replaced_routine_is_called_by_the_numpy_path(monkeypatch):
    import whitted.geometry.sphere as sphere
    from whitted.accel.engine import CompiledBVH, unsupported

    scene = load_scene(ROOT / "reference_scenes" / "prim_sphere.toml")
    groups = compile_shapes(scene.objects)
    assert unsupported(groups) == ""
    calls = []
    original = sphere.hit_distance_quadratic

    def student_version(origins, directions, centers, radii, t_min=0.0):  # no @jitable: a student's
        calls.append(len(origins))
        return original(origins, directions, centers, radii, t_min)

    monkeypatch.setattr(sphere, "hit_distance_quadratic", student_version)
    monkeypatch.setitem(sphere.SphereGroup.METHODS, "quadratic", student_version)
    assert "not the project's own" in unsupported(groups)
    intersector = make_intersector("auto", groups)
    assert not isinstance(intersector, CompiledBVH)
    o = np.zeros((4, 3)) + [0.0, 0.0, 5.0]
    intersector.first_hit(Query(o, np.tile([0.0, 0.0, -1.0], (4, 1))))
    assert calls, "the student's routine was not called"


def test_numpy_on_request_and_without_numba(monkeypatch, tmp_path):
    from whitted.accel.engine import CompiledBVH

    scene = load_scene(ROOT / "reference_scenes" / "prim_sphere.toml")
    groups = compile_shapes(scene.objects)
    monkeypatch.setenv("WHITTED_ENGINE", "numpy")
    assert not isinstance(make_intersector("auto", groups), CompiledBVH)
    # a process where numba cannot be imported: a notice (on a scene above auto's
    # brute-force size, where the engine would be used), and the numpy path's image
    out = tmp_path / "a.png"
    big = ROOT / "reference_scenes" / "mesh_torus.toml"
    code = ("import sys; sys.modules['numba'] = None\n"
            "from whitted.cli import main\n"
            f"raise SystemExit(main(['render', {str(big)!r}, "
            f"'--width', '16', '--height', '12', '-o', {str(out)!r}]))")
    env = {**__import__('os').environ, "PYTHONPATH": str(ROOT / "src")}
    env.pop("WHITTED_ENGINE", None)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    notices = [line for line in done.stderr.splitlines() if "numba is not importable" in line]
    assert len(notices) == 1, done.stderr


def test_a_stub_goes_without_the_engines_mark():
    from whitted.assignments.stubs import splice_function, stub_function

    source = (ROOT / "src" / "whitted" / "geometry" / "sphere.py").read_text()
    stub = stub_function(source, "hit_distance_quadratic", "the quadratic")
    namespace: dict = {}
    exec(compile(stub, "sphere_stub.py", "exec"), namespace)
    assert not getattr(namespace["hit_distance_quadratic"], "__jitable__", False)
    assert getattr(namespace["hit_distance_geometric"], "__jitable__", False)  # the others keep theirs
    student = stub.replace("raise NotImplementedError('hit_distance_quadratic is not written yet (see its docstring)')",
                           "return hit_distance_geometric(origins, directions, centers, radii, t_min)")
    spliced = splice_function(source, "hit_distance_quadratic", student)
    exec(compile(spliced, "sphere_spliced.py", "exec"), namespace)
    assert not getattr(namespace["hit_distance_quadratic"], "__jitable__", False)
