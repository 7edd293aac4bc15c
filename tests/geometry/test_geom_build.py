"""compile_shapes: one group per kind, object indices, fanned patches, dropped degenerates."""

import warnings

import numpy as np
import pytest

from whitted.errors import InputError
from whitted.geometry.build import compile_shapes
from whitted.scene.model import Box, Cone, Mesh, Patch, Plane, Polygon, SceneObject, Sphere, Triangle

SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)


def obj(shape, where=""):
    return SceneObject(shape, "m", where=where)


def scene():
    z = np.zeros(3)
    return [
        obj(Sphere(np.array([0, 0, 5.0]), 1.0)),  # 0
        obj(Plane(z, np.array([0, 0, 3.0]))),  # 1
        obj(Polygon(SQUARE)),  # 2
        obj(Triangle(z, np.array([1, 0, 0.0]), np.array([0, 1, 0.0]))),  # 3
        obj(Patch(SQUARE + [0, 0, 1], np.array([[0, 0, 1.0], [0, 1, 1], [1, 0, 1], [0, 0, 1]]))),  # 4
        obj(Mesh(SQUARE, np.array([[0, 1, 2], [0, 2, 3]]))),  # 5
        obj(Box(np.ones(3), z)),  # 6 (corners swapped)
        obj(Cone(z, 1.0, np.array([0, 0, 1.0]), 0.5)),  # 7
        obj(Sphere(z, 0.0)),  # 8: degenerate
        obj(Triangle(z, np.ones(3), 2 * np.ones(3))),  # 9: degenerate
        obj(Polygon(np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3.0]]))),  # 10: degenerate
        obj(Cone(z, 1.0, z, 2.0)),  # 11: degenerate
        obj(Mesh(SQUARE, np.array([[0, 1, 2], [1, 1, 1]]), normals=np.tile([0, 0, 1.0], (4, 1)))),  # 12
    ]


def by_kind(groups):
    return {g.kind: g for g in groups}


def test_one_group_per_kind_in_order():
    groups = compile_shapes(scene())
    assert [g.kind for g in groups] == ["sphere", "plane", "polygon", "triangle", "box", "cone"]
    g = by_kind(groups)
    assert g["sphere"].object_index.tolist() == [0]
    assert g["plane"].object_index.tolist() == [1]
    np.testing.assert_array_equal(g["plane"].plane_normals, [[0, 0, 1]])
    assert g["polygon"].object_index.tolist() == [2]
    # Triangle 3, the patch fanned into 2, the mesh's 2 faces, mesh 12's one good face.
    assert g["triangle"].object_index.tolist() == [3, 4, 4, 5, 5, 12]
    assert g["triangle"].smooth.tolist() == [False, True, True, False, False, True]
    assert g["box"].object_index.tolist() == [6]
    np.testing.assert_array_equal(g["box"].lo, [[0, 0, 0]])
    assert g["cone"].object_index.tolist() == [7]
    for group in groups:
        lo, hi = group.bounds()
        assert lo.shape == hi.shape == (group.count, 3)
        assert np.all(lo <= hi)


def test_kinds_not_present_are_skipped_and_tests_are_passed_on():
    groups = compile_shapes([obj(Sphere(np.zeros(3), 2.0))], sphere_test="geometric", polygon_test="angle_sum")
    assert [g.kind for g in groups] == ["sphere"]
    assert groups[0].method == "geometric"
    groups = compile_shapes([obj(Polygon(SQUARE))], polygon_test="angle_sum")
    assert groups[0].inside_test == "angle_sum"
    assert compile_shapes([]) == []
    assert compile_shapes([obj(Sphere(np.zeros(3), 0.0))]) == []
    with pytest.raises(ValueError):
        compile_shapes([], sphere_test="cubic")
    with pytest.raises(ValueError):
        compile_shapes([], polygon_test="winding")


def test_patch_normals_are_interpolated():
    g = by_kind(compile_shapes(scene()))["triangle"]
    # The patch's first fan triangle (0, 1, 2) at vertex 1 has the (normalised) vertex normal.
    p = np.array([[1, 0, 1.0]])
    geo, shade = g.normals(p, np.array([1]))
    np.testing.assert_allclose(geo, [[0, 0, 1]])
    np.testing.assert_allclose(shade, [[0, 1 / np.sqrt(2), 1 / np.sqrt(2)]])


def test_bad_input_raises_input_error():
    with pytest.raises(InputError, match="radius") as e:
        compile_shapes([obj(Sphere(np.zeros(3), -1.0), where="a.nff:12")])
    assert e.value.file == "a.nff" and e.value.line == 12
    with pytest.raises(InputError):
        compile_shapes([obj(Polygon(np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]])))])
    with pytest.raises(InputError):
        compile_shapes([obj(Mesh(SQUARE, np.array([[0, 1, 4]])))])


def test_random_rays_give_no_nan_and_no_warnings_and_bundles_match_single_rays():
    groups = compile_shapes(scene())
    rng = np.random.default_rng(1)
    m = 500
    o = rng.uniform(-3, 6, (m, 3))
    d = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:50, 0] = 0.0  # some axis-parallel rays
    d[:50] /= np.linalg.norm(d[:50], axis=1, keepdims=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for g in groups:
            for p in range(g.count):
                prims = np.full(m, p)
                t = g.hit_distance(o, d, prims, t_min=1e-9)
                assert not np.any(np.isnan(t)) and np.all(t > 1e-9)
                single = [g.hit_distance(o[k : k + 1], d[k : k + 1], prims[:1], 1e-9)[0] for k in range(0, m, 50)]
                np.testing.assert_array_equal(single, t[::50])
                hit = np.isfinite(t)
                geo, shade = g.normals(o[hit] + t[hit, None] * d[hit], prims[hit])
                np.testing.assert_allclose(np.linalg.norm(geo, axis=1), 1.0)
                np.testing.assert_allclose(np.linalg.norm(shade, axis=1), 1.0)
