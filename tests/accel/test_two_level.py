"""Instances, two levels (whitted.accel.engine.two_level, whitted.accel.instances):

* the compiled two-level walk takes a scene of instances (groups of
  spheres, triangles, boxes, polygons placed turned and unevenly scaled,
  with a plane and objects of the scene's own), and its first hits (t,
  group, primitive, object) equal brute force's, to the bit, on random
  rays and in the rendered image;
* the transform step is one routine: the compiled walk and the numpy path
  take a ray into group space to the same bits;
* a feeler blocked by an instance names the member that blocks it, in every
  structure (not the group's first member);
* nested TOML groups render as the same shapes placed one by one.
"""

from __future__ import annotations

import numpy as np
import pytest

from whitted import kernels
from whitted.accel import INTERSECTORS, make_intersector
from whitted.accel.interface import Query
from whitted.geometry.build import compile_shapes
from whitted.scene.toml_format import load_toml
from whitted.trace.render import render

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason=kernels.REASON)

SCENE = """\
[render]
width = 40
height = 30
max_depth = 2
background = [0.1, 0.1, 0.2]
ambient = [0.2, 0.2, 0.2]

[camera]
eye = [0.5, 3.0, 9.0]
look_at = [0, 0.5, 0]
fov = 50

[[lights]]
type = "point"
position = [4, 6, 5]

[materials.m]
color = [0.8, 0.5, 0.3]
kd = 0.7
ks = 0.3
coef_refl = 0.2

[materials.n]
color = [0.3, 0.6, 0.9]
kd = 0.8

[[objects]]
type = "plane"
point = [0, -0.5, 0]
normal = [0, 1, 0]
material = "n"

[[objects]]
type = "sphere"
name = "own ball"
center = [0.4, 0.2, 1.5]
radius = 0.4
material = "m"

[groups.thing]
[[groups.thing.objects]]
type = "sphere"
name = "ball"
center = [0, 0.6, 0]
radius = 0.5
material = "m"
[[groups.thing.objects]]
type = "box"
name = "block"
min = [-0.6, -0.5, -0.6]
max = [0.6, 0.1, 0.6]
material = "n"
[[groups.thing.objects]]
type = "triangle"
name = "sail"
vertices = [[0.7, -0.5, 0], [1.3, -0.5, 0], [1.0, 1.2, 0.1]]
material = "m"
[[groups.thing.objects]]
type = "polygon"
name = "flag"
vertices = [[-1.3, -0.5, 0], [-0.7, -0.5, 0], [-0.7, 0.8, 0], [-1.0, 1.1, 0], [-1.3, 0.8, 0]]
material = "n"

[groups.pebble]
transform = [{scale = [1, 1.5, 1]}]  # the group's own: folded into each placement
[[groups.pebble.objects]]
type = "sphere"
center = [0, 0, 0]
radius = 0.3
material = "n"

[[objects]]
type = "instance"
group = "thing"
transform = [{translate = [-2, 0, 0]}]

[[objects]]
type = "instance"
group = "thing"
transform = [{scale = [1.3, 0.7, 1.0]}, {rotate = {axis = [0, 1, 0], angle = 40}}, {translate = [1.8, 0, -1]}]

[[objects]]
type = "instance"
group = "thing"
transform = [{rotate = {axis = [1, 0, 1], angle = 25}}, {scale = 0.8}, {translate = [0, 0.3, -3]}]

[[objects]]
type = "instance"
group = "pebble"
transform = [{scale = [2, 1, 1]}, {translate = [-0.8, 0, 2]}]
"""


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "instances.toml"
    path.write_text(SCENE)
    return load_toml(path)


def random_rays(n, seed=3):
    rng = np.random.default_rng(seed)
    origins = np.array([0.5, 3.0, 9.0]) + rng.normal(scale=0.3, size=(n, 3))
    targets = rng.uniform([-3.5, -0.6, -4.0], [3.5, 2.0, 2.5], size=(n, 3))
    d = targets - origins
    return origins, d / np.linalg.norm(d, axis=1, keepdims=True)


@needs_numba
def test_the_two_level_walk_gives_brute_force_hits_and_image(scene, monkeypatch):
    from whitted.accel.engine.two_level import TwoLevelBVH

    monkeypatch.delenv("WHITTED_ENGINE", raising=False)
    groups = compile_shapes(scene.objects, groups=scene.groups)
    engine = make_intersector("compiled", groups)
    assert isinstance(engine, TwoLevelBVH), "the two-level walk did not take the scene"
    brute = make_intersector("none", groups)
    o, d = random_rays(3000)
    for t_min in (0.0, 1e-3):
        a, b = engine.first_hit(Query(o, d, t_min)), brute.first_hit(Query(o, d, t_min))
        for field in ("t", "group", "prim", "obj"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        assert np.count_nonzero(np.isin(a.obj, [i for i, obj in enumerate(scene.objects) if obj.instance])) > 300
    t_max = np.where(np.isfinite(b.t), b.t, 50.0) * np.random.default_rng(0).uniform(0.5, 1.5, len(o))
    blocked_e, blocked_b = engine.any_hit(Query(o, d, t_max=t_max)), brute.any_hit(Query(o, d, t_max=t_max))
    np.testing.assert_array_equal(blocked_e >= 0, blocked_b >= 0)
    reference = render(scene, workers=1)  # auto: the compiled engine
    scene.settings.accel = "none"
    np.testing.assert_array_equal(render(scene, workers=1), reference)


@needs_numba
def test_one_transform_step_for_both_paths():
    from numba import njit

    from whitted.geometry.transform import ray_to_object_space, transform_ray

    @njit
    def one(m, o, d):
        return transform_ray((m[0, 0], m[0, 1], m[0, 2]), (m[1, 0], m[1, 1], m[1, 2]), (m[2, 0], m[2, 1], m[2, 2]),
                             m[0, 3], m[1, 3], m[2, 3], (o[0], o[1], o[2]), (d[0], d[1], d[2]))

    rng = np.random.default_rng(5)
    inverse = rng.normal(size=(200, 4, 4))
    o, d = rng.normal(size=(200, 3)), rng.normal(size=(200, 3))
    bundle_o, bundle_d = ray_to_object_space(inverse, o, d)
    for k in range(200):
        ok, dk = one(inverse[k], o[k], d[k])
        assert np.array_equal(ok, bundle_o[k]) and np.array_equal(dk, bundle_d[k])


@pytest.mark.parametrize("accel", list(INTERSECTORS))
def test_a_feeler_blocked_by_an_instance_names_the_member(scene, accel):
    groups = compile_shapes(scene.objects, groups=scene.groups)
    intersector = make_intersector(accel, groups)
    names = [obj.name for obj in scene.objects]
    # onto instance 1 of 'thing' (moved to x = -2), each feeler through one member only: the ball (from the
    # front, above the block), the block (from above, beside the ball), the sail (from above)
    o = np.array([[-2.0, 0.9, 5.0], [-2.5, 5.0, 0.5], [-1.0, 5.0, 0.05]])
    d = np.array([[0.0, 0.0, -1.0], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0]])
    blocker = intersector.any_hit(Query(o, d, t_max=np.full(3, 5.2)))
    assert [names[b] for b in blocker] == ["instance 1/ball", "instance 1/block", "instance 1/sail"]
    hits = intersector.first_hit(Query(o, d))
    assert [names[b] for b in hits.obj] == ["instance 1/ball", "instance 1/block", "instance 1/sail"]
    np.testing.assert_allclose(hits.t, [5.0 - 0.4, 5.0 - 0.1, 5.0 - 0.35], atol=1e-12)


def test_a_groups_own_transform_is_folded_into_its_placements(scene):
    from whitted.geometry.instance import InstanceGroup
    from whitted.geometry.transform import TransformedGroup

    groups = compile_shapes(scene.objects, groups=scene.groups)
    pebble = [g for g in groups if isinstance(g, InstanceGroup) and g.name == "pebble"][0]
    assert not any(isinstance(g, TransformedGroup) for g in pebble.inner_groups)
    np.testing.assert_allclose(pebble.matrices[0], np.diag([2.0, 1.5, 1.0, 1.0]) + np.array(
        [[0, 0, 0, -0.8], [0, 0, 0, 0], [0, 0, 0, 2.0], [0, 0, 0, 0]]))
    scene.settings.accel = "bvh"
    two_level = render(scene, workers=1)
    scene.groups = {}  # every member placed on its own, with its whole transform
    assert np.abs(render(scene, workers=1) - two_level).max() < 1e-9


NESTED = """\
[render]
width = 32
height = 24

[camera]
eye = [0, 1, 3.2]
look_at = [0, 0.3, 0]

[[lights]]
type = "point"
position = [2, 4, 3]

[materials.m]
color = [0.8, 0.5, 0.3]

[materials.n]
color = [0.2, 0.5, 0.9]

[groups.leaf]
transform = [{scale = [1, 0.5, 1]}]
[[groups.leaf.objects]]
type = "sphere"
center = [0, 0, 0]
radius = 0.4
material = "m"
[[groups.leaf.objects]]
type = "box"
min = [-0.1, -1.2, -0.1]
max = [0.1, 0, 0.1]
material = "n"

[groups.branch]
transform = [{rotate = {axis = [0, 0, 1], angle = 15}}]
[[groups.branch.objects]]
type = "instance"
group = "leaf"
transform = [{translate = [-0.6, 0.4, 0]}]
[[groups.branch.objects]]
type = "instance"
group = "leaf"
transform = [{scale = 0.7}, {translate = [0.6, 0.2, 0]}]

[[objects]]
type = "instance"
group = "branch"
transform = [{translate = [-1, 0, 0]}]

[[objects]]
type = "instance"
group = "branch"
transform = [{rotate = {axis = [0, 1, 0], angle = 60}}, {translate = [1.2, 0, -0.5]}]
"""

FLAT_OBJECT = """
[[objects]]
type = "{kind}"
material = "{material}"
{keys}
transform = [{{matrix = {matrix}}}]
"""


def test_nested_groups_are_the_shapes_placed_one_by_one(tmp_path):
    nested = tmp_path / "nested.toml"
    nested.write_text(NESTED)
    scene = load_toml(nested)
    assert [o.name for o in scene.objects][:2] == ["instance 1/instance 1/sphere 1", "instance 1/instance 1/box 1"]
    assert [o.instance for o in scene.objects] == [("branch", i, k) for i in range(2) for k in range(4)]
    # the same shapes written out one by one, each with its whole matrix (branch placement @ branch @ leaf
    # placement @ leaf), no groups at all
    keys = {"sphere": 'center = [0, 0, 0]\nradius = 0.4', "box": 'min = [-0.1, -1.2, -0.1]\nmax = [0.1, 0, 0.1]'}
    body = NESTED[:NESTED.index("[groups.leaf]")]
    for obj in scene.objects:
        kind = "sphere" if "sphere" in obj.name else "box"
        rows = ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in obj.transform)
        body += FLAT_OBJECT.format(kind=kind, material=obj.material, keys=keys[kind], matrix=f"[{rows}]")
    flat_path = tmp_path / "flat.toml"
    flat_path.write_text(body)
    flat = load_toml(flat_path)
    assert not flat.groups
    for accel in ("none", "bvh"):
        scene.settings.accel = flat.settings.accel = accel
        image = render(scene, workers=1)
        assert np.abs(image - render(flat, workers=1)).max() < 1e-9
        assert np.mean(np.any(image != scene.settings.background, axis=2)) > 0.1


def test_a_group_that_contains_itself_is_an_error_at_its_line(tmp_path):
    text = NESTED.replace('[[groups.leaf.objects]]\ntype = "sphere"',
                          '[[groups.leaf.objects]]\ntype = "instance"\ngroup = "branch"\n'
                          '[[groups.leaf.objects]]\ntype = "sphere"')
    path = tmp_path / "cycle.toml"
    path.write_text(text)
    from whitted.errors import InputError

    with pytest.raises(InputError) as caught:
        load_toml(path)
    # leaf (read first) places branch, which places leaf: the cycle closes at branch's instance of leaf
    line = text.splitlines().index('group = "leaf"') + 1
    assert caught.value.line == line and "would contain itself" in caught.value.message, str(caught.value)
