"""Procedural scenes and meshes, written by the project (no external files).

``torus_mesh`` makes the OBJ of the mesh reference scene
(``python -m whitted.scene.generators`` writes ``reference_scenes/meshes/torus.obj``).
"""

from __future__ import annotations

import sys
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
