"""The SPD generators: the sphereflake and the tetrahedral pyramid are Haines' objects."""

import numpy as np
import pytest

from whitted.scene.generators import balls_nff, spd_scene, sphereflake_spheres, tetra_nff, tetra_triangles
from whitted.scene.load import load_scene


def shapes(scene):
    """(kind, numbers) of every object, in order."""
    out = []
    for o in scene.objects:
        s = o.shape
        kind = type(s).__name__
        if kind == "Sphere":
            out.append((kind, np.r_[s.center, s.radius]))
        elif kind == "Triangle":
            out.append((kind, np.r_[s.v0, s.v1, s.v2]))
        else:
            out.append((kind, np.asarray(s.vertices, dtype=float).ravel()))
    return out


def assert_same_scene(generated, shipped):
    a, b = shapes(generated), shapes(shipped)
    assert len(a) == len(b)
    for (ka, va), (kb, vb) in zip(a, b):
        assert ka == kb
        np.testing.assert_allclose(va, vb, rtol=1e-5, atol=2e-6)  # the files keep 6 digits
    assert [o.material for o in generated.objects] == [o.material for o in shipped.objects]
    for name in ("eye", "look_at", "up", "fov"):
        np.testing.assert_allclose(getattr(generated.camera, name), getattr(shipped.camera, name), rtol=1e-5)
    assert [tuple(l.position) for l in generated.lights] == [tuple(l.position) for l in shipped.lights]
    assert generated.materials.keys() == shipped.materials.keys()
    for key, m in generated.materials.items():
        for field, value in vars(m).items():
            other = vars(shipped.materials[key])[field]
            if isinstance(value, str) or value is None:
                assert value == other, field
            else:
                np.testing.assert_allclose(np.asarray(value, dtype=float), np.asarray(other, dtype=float))


@pytest.mark.parametrize("name, size, file", [("balls", 1, "balls_s1"), ("balls", 2, "balls_s2"),
                                              ("tetra", 1, "tetra_s1"), ("tetra", 3, "tetra_s3")])
def test_generated_scene_is_the_spd_file(spd_dir, name, size, file):
    assert_same_scene(spd_scene(name, size), load_scene(spd_dir / f"{file}.nff"))


def test_generated_text_matches_the_files_line_for_line(spd_dir):
    assert tetra_nff(3) == (spd_dir / "tetra_s3.nff").read_text()
    ours = balls_nff(2).splitlines()
    theirs = (spd_dir / "balls_s2.nff").read_text().splitlines()
    assert len(ours) == len(theirs)
    # the same but for rounding noise: coordinates of 1e-16 print differently
    differ = [(a, b) for a, b in zip(ours, theirs) if a != b]
    assert all(abs(float(x) - float(y)) < 1e-12 for a, b in differ for x, y in zip(a.split()[1:], b.split()[1:]))


def test_default_sphereflake_matches_balls_default(spd_dir):
    """Size 4: children of spheres pointing straight down must not be twisted by rounding."""
    centres, radii = sphereflake_spheres(4)
    theirs = np.array([[float(v) for v in line.split()[1:]]
                       for line in (spd_dir / "balls_default.nff").read_text().splitlines() if line.startswith("s ")])
    np.testing.assert_allclose(np.c_[centres, radii], theirs, rtol=1e-5, atol=2e-6)


def test_sizes_and_counts():
    for size in range(0, 4):
        c, r = sphereflake_spheres(size)
        assert len(c) == sum(9**k for k in range(size + 1))
        assert r.min() == pytest.approx(0.5 / 3**size)
    for size in (1, 2, 4):
        tris = tetra_triangles(size)
        assert tris.shape == (4**size, 3, 3)
        # all inside the unit cube's tetrahedron, edges halving with each level
        assert np.abs(tris).max() == 1.0
        assert np.linalg.norm(tris[0, 1] - tris[0, 0]) == pytest.approx(2 * np.sqrt(2) / 2 ** (size - 1))
