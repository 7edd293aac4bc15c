"""Procedural scenes and meshes, written by the project (no external files).

``torus_mesh`` makes the OBJ of the mesh reference scene
(``python -m whitted.scene.generators`` writes ``reference_scenes/meshes/torus.obj``).

``balls_nff`` (the sphereflake) and ``tetra_nff`` (the tetrahedral pyramid)
write two of Eric Haines' Standard Procedural Databases at any size factor,
as NFF text with the SPD's own viewpoint, lights and fills, so the SPD
benchmark needs no external file; ``spd_scene`` loads one through the NFF
loader.  The geometry is Haines' (same spheres and triangles, in the same
order); the code is ours.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from whitted.scene.model import Mesh


def torus_mesh(major: float = 0.8, minor: float = 0.3, n_major: int = 32, n_minor: int = 16) -> Mesh:
    """A torus around the y axis, centred at the origin, with exact vertex normals."""
    u = 2.0 * np.pi * np.arange(n_major) / n_major  # around the y axis
    v = 2.0 * np.pi * np.arange(n_minor) / n_minor  # around the tube
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = np.stack([np.cos(uu), np.zeros_like(uu), np.sin(uu)], axis=-1)
    normals = np.cos(vv)[..., None] * ring + np.sin(vv)[..., None] * np.array([0.0, 1.0, 0.0])
    vertices = major * ring + minor * normals
    i, j = np.meshgrid(np.arange(n_major), np.arange(n_minor), indexing="ij")
    a = i * n_minor + j
    b = ((i + 1) % n_major) * n_minor + j
    c = ((i + 1) % n_major) * n_minor + (j + 1) % n_minor
    d = i * n_minor + (j + 1) % n_minor
    faces = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3), np.stack([a, c, b], -1).reshape(-1, 3)])
    return Mesh(vertices.reshape(-1, 3), faces, normals.reshape(-1, 3))


def _g(x: float) -> str:
    """A number as the SPD programs print it (C's %g: 6 significant digits)."""
    return f"{x:g}"


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-handed rotation by angle about the unit axis (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


def _from_z(direction: np.ndarray) -> np.ndarray:
    """The rotation that takes +z to the unit vector direction.

    Within rounding of +-z the axis z x direction is noise and would twist
    the children arbitrarily; there the exact case is taken (identity, or a
    half turn about y), as Haines' program does for exactly +-z."""
    if direction[2] >= 1.0 - 1e-9:
        return np.eye(3)
    if direction[2] <= -1.0 + 1e-9:
        return _rotation(np.array([0.0, 1.0, 0.0]), np.pi)
    axis = np.cross([0.0, 0.0, 1.0], direction)
    return _rotation(axis / np.linalg.norm(axis), float(np.arccos(direction[2])))


def sphereflake_spheres(size: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Centres (N, 3) and radii (N,) of Haines' sphereflake at a size factor:
    a sphere of radius 1/2 at the origin, and on every sphere nine of a third
    its radius -- six round its equator, three on its upper half -- down to
    ``size`` levels (sum of 9^k, k = 0..size, spheres), parent before children."""
    # The nine directions for a parent standing on +z: three tilted up from
    # the equator by asin(2 / sqrt 6), then the trio turned by 120 and 240 degrees.
    d = 1.0 / np.sqrt(2.0)
    trio = np.array([[d, d, 0.0], [d, 0.0, -d], [0.0, d, -d]])
    tilt = _rotation(np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0), float(np.arcsin(2.0 / np.sqrt(6.0))))
    trio = trio @ tilt.T
    nine = np.concatenate([trio @ _rotation(np.array([0.0, 0.0, 1.0]), k * 2.0 * np.pi / 3.0).T for k in range(3)])
    centres, radii = [], []

    def bloom(depth: int, centre: np.ndarray, radius: float, direction: np.ndarray) -> None:
        centres.append(centre)
        radii.append(radius)
        if depth == 0:
            return
        reach = radius * (1.0 + 1.0 / 3.0)  # child centres sit on the parent's surface + their radius
        turned = nine @ _from_z(direction).T
        for v in turned:  # the nine children, in Haines' order
            bloom(depth - 1, centre + reach * v, radius / 3.0, v)

    bloom(size, np.zeros(3), 0.5, np.array([0.0, 0.0, 1.0]))
    return np.array(centres), np.array(radii)


def balls_nff(size: int = 4) -> str:
    """The SPD "balls" scene (sphereflake on a square floor, three lights) as NFF text."""
    lines = ["b 0.078 0.361 0.753", "v", "from 2.1 1.3 1.7", "at 0 0 0", "up 0 0 1", "angle 45",
             "hither 0.01", "resolution 512 512", "l 4 3 2", "l 1 -4 4", "l -3 1 5",
             "f 1 0.75 0.33 0.8 0 100000 0 1", "p 4"]
    for x, y in ((12, 12), (-12, 12), (-12, -12), (12, -12)):  # the floor, 24 x 24, under the flake
        lines.append(f"{x} {y} -0.5")
    lines.append("f 1 0.9 0.7 0.5 0.5 3.0827 0 1")
    centres, radii = sphereflake_spheres(size)
    lines += [f"s {_g(c[0])} {_g(c[1])} {_g(c[2])} {_g(r)}" for c, r in zip(centres, radii)]
    return "\n".join(lines) + "\n"


# the corners of the cube [-1, 1]^3 with x y z = +1: a regular tetrahedron, in Haines' order
_TETRA_CORNERS = np.array([[-1.0, -1.0, 1.0], [-1.0, 1.0, -1.0], [1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
# its faces: corners (f, f+1, f+2) mod 4, the odd ones reversed (outward by the right-hand rule)
_TETRA_FACES = np.array([[0, 1, 2], [3, 2, 1], [2, 3, 0], [1, 0, 3]])


def tetra_triangles(size: int = 6) -> np.ndarray:
    """Triangles (4^size, 3, 3) of Haines' tetrahedral pyramid (a Sierpinski
    tetrahedron): the tetrahedron in the cube [-1, 1]^3 replaced ``size - 1``
    times by the four half-size ones at its corners."""
    centres, half = np.zeros((1, 3)), 1.0
    for _ in range(max(size, 1) - 1):  # levels of the recursion, depth first order kept below
        centres = (centres[:, None, :] + 0.5 * half * _TETRA_CORNERS[None, :, :]).reshape(-1, 3)
        half /= 2.0
    corners = centres[:, None, :] + half * _TETRA_CORNERS[None, :, :]  # (T, 4, 3)
    return corners[:, _TETRA_FACES].reshape(-1, 3, 3)


def tetra_nff(size: int = 6) -> str:
    """The SPD "tetra" scene (one light) as NFF text."""
    lines = ["b 0.078 0.361 0.753", "v", "from 1.02285 -3.17715 -2.17451", "at -0.004103 -0.004103 0.216539",
             "up -0.816497 -0.816497 0.816497", "angle 45", "hither 1", "resolution 512 512",
             "l 2 -18 -5", "f 1 0.2 0.2 1 0 100000 0 0"]
    for tri in tetra_triangles(size):
        lines.append("p 3")
        lines += [f"{_g(v[0])} {_g(v[1])} {_g(v[2])}" for v in tri]
    return "\n".join(lines) + "\n"


SPD_GENERATORS = {"balls": balls_nff, "tetra": tetra_nff}


def spd_scene(name: str, size: int):
    """Generate the SPD scene ``name`` ("balls" or "tetra") at a size factor
    and load it with the NFF loader (the SPD's own mapping into our model)."""
    from whitted.scene.load import load_scene

    text = SPD_GENERATORS[name](size)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}_s{size}.nff"
        path.write_text(text)
        return load_scene(path)


def main(argv: list[str] | None = None) -> int:
    from whitted.scene.obj import save_obj

    root = Path(argv[0]) if argv else Path(__file__).resolve().parents[3] / "reference_scenes"
    path = root / "meshes" / "torus.obj"
    path.parent.mkdir(parents=True, exist_ok=True)
    save_obj(path, torus_mesh())
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
