"""Tests of the OBJ mesh reader and writer (whitted.scene.obj)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from whitted.errors import InputError
from whitted.scene.model import Mesh
from whitted.scene.obj import load_obj, save_obj

SQUARE = """\
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
"""


def write(tmp_path: Path, text: str, name: str = "mesh.obj") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def load_text(tmp_path: Path, text: str) -> Mesh:
    return load_obj(write(tmp_path, text))


def expect_error(tmp_path: Path, text: str, line: int | None, fragment: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(InputError) as caught:
        load_obj(path)
    assert caught.value.file == str(path)
    assert caught.value.line == line, str(caught.value)
    assert fragment in caught.value.message, str(caught.value)


def test_plain_faces(tmp_path):
    mesh = load_text(tmp_path, SQUARE + "f 1 2 3\nf 1 3 4\n")
    assert mesh.vertices.shape == (4, 3)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])
    assert mesh.normals is None
    assert mesh.source == str(tmp_path / "mesh.obj")


def test_quad_is_fanned(tmp_path):
    mesh = load_text(tmp_path, SQUARE + "f 1 2 3 4\n")
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])


def test_pentagon_is_fanned(tmp_path):
    mesh = load_text(tmp_path, SQUARE + "v 0.5 2 0\nf 1 2 3 5 4\n")
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 4], [0, 4, 3]])


def test_texture_coordinates_are_ignored(tmp_path):
    text = SQUARE + "vt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n"
    mesh = load_text(tmp_path, text)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])
    assert mesh.normals is None


def test_negative_indices(tmp_path):
    mesh = load_text(tmp_path, SQUARE + "f -4 -3 -2\nv 5 5 5\nf -1 -5 -4\n")
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [4, 0, 1]])


def test_normals_with_v_double_slash_vn(tmp_path):
    text = SQUARE + "vn 0 0 1\nf 1//1 2//1 3//1 4//1\n"
    mesh = load_text(tmp_path, text)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])
    np.testing.assert_array_equal(mesh.normals, [[0, 0, 1]] * 4)
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])


def test_normals_with_v_vt_vn_and_negative_indices(tmp_path):
    text = SQUARE + "vt 0 0\nvn 0 0 1\nvn 0 0 -1\nf 1/1/-2 2/1/-2 3/-1/-2\n"
    mesh = load_text(tmp_path, text)
    # vertex 4 is not used by any face, so it is dropped
    assert mesh.vertices.shape == (3, 3)
    np.testing.assert_array_equal(mesh.normals, [[0, 0, 1]] * 3)


def test_vertex_with_two_normals_is_duplicated(tmp_path):
    # a crease: vertices 2 and 3 are used with normal 1 and normal 2
    text = SQUARE + "vn 0 0 1\nvn 1 0 0\nf 1//1 2//1 3//1\nf 2//2 3//2 4//2\n"
    mesh = load_text(tmp_path, text)
    assert mesh.vertices.shape == (6, 3)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [4, 5, 3]])
    np.testing.assert_array_equal(mesh.vertices[4], mesh.vertices[1])
    np.testing.assert_array_equal(mesh.vertices[5], mesh.vertices[2])
    for face, normal in zip(mesh.faces, [[0, 0, 1], [1, 0, 0]]):
        np.testing.assert_array_equal(mesh.normals[face], [normal] * 3)


def test_normals_dropped_unless_every_corner_has_one(tmp_path):
    mesh = load_text(tmp_path, SQUARE + "vn 0 0 1\nf 1//1 2//1 3//1\nf 1 3 4\n")
    assert mesh.normals is None
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])


def test_ignored_statements_comments_and_continuations(tmp_path):
    text = (
        "# a comment\nmtllib x.mtl\no thing\ng group\ns 1\nusemtl red\n"
        + SQUARE
        + "f 1 2 \\\n 3   # continued\nl 1 2\n"
    )
    mesh = load_text(tmp_path, text)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])


def test_save_and_load_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    vertices = rng.normal(size=(5, 3))
    normals = rng.normal(size=(5, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    faces = np.array([[0, 1, 2], [2, 3, 4], [4, 0, 2]])
    for mesh in (Mesh(vertices, faces), Mesh(vertices, faces, normals)):
        path = tmp_path / "round.obj"
        save_obj(path, mesh)
        again = load_obj(path)
        np.testing.assert_array_equal(again.vertices, mesh.vertices)
        np.testing.assert_array_equal(again.faces, mesh.faces)
        if mesh.normals is None:
            assert again.normals is None
        else:
            np.testing.assert_array_equal(again.normals, mesh.normals)


# -- mistakes --------------------------------------------------------------------


def test_index_out_of_range(tmp_path):
    expect_error(tmp_path, SQUARE + "f 1 2 5\n", 5, "vertex index 5 is out of range")


def test_index_zero(tmp_path):
    expect_error(tmp_path, SQUARE + "f 0 1 2\n", 5, "start at 1")


def test_negative_index_too_far_back(tmp_path):
    expect_error(tmp_path, SQUARE + "f -1 -2 -5\n", 5, "vertex index -5 is out of range")


def test_normal_index_out_of_range(tmp_path):
    expect_error(tmp_path, SQUARE + "vn 0 0 1\nf 1//1 2//2 3//1\n", 6, "normal index 2")


def test_face_with_two_corners(tmp_path):
    expect_error(tmp_path, SQUARE + "\nf 1 2\n", 6, "at least 3 corners")


def test_bad_corner(tmp_path):
    expect_error(tmp_path, SQUARE + "f 1/2/3/4 2 3\n", 5, "bad face corner")


def test_bad_vertex(tmp_path):
    expect_error(tmp_path, "v 0 0\n", 1, "vertex needs 3 numbers")
    expect_error(tmp_path, "v 0 zero 0\n", 1, "must be numbers")


def test_unknown_statement(tmp_path):
    expect_error(tmp_path, SQUARE + "curv 0 1 1 2\n", 5, "unknown OBJ statement 'curv'")


def test_no_faces(tmp_path):
    expect_error(tmp_path, SQUARE, None, "no faces")


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_obj(tmp_path / "absent.obj")
