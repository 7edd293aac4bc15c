"""What every intersection routine provides (lecture: "Intersection calculations").

The scene's shapes are compiled into *primitive groups*, one per kind of shape
(all spheres together, all triangles together, ...), each holding its
primitives in numpy arrays.  A group answers for *pairs* (ray k, primitive
prims[k]): the brute-force tracer pairs every ray with every primitive, an
acceleration structure pairs each ray only with the candidates it finds, and
both call the same routine.  A single ray explaining one pixel is a bundle of
one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class PrimitiveGroup(ABC):
    """All primitives of one kind of shape.

    ``object_index[p]`` is the index in ``scene.objects`` of the object that
    primitive ``p`` belongs to (a mesh is one object, many primitives).
    """

    kind: str = "primitive"
    object_index: np.ndarray  # (P,) int

    @property
    def count(self) -> int:
        return len(self.object_index)

    @abstractmethod
    def hit_distance(
        self, origins: np.ndarray, directions: np.ndarray, prims: np.ndarray, t_min: float = 0.0
    ) -> np.ndarray:
        """Ray parameter of the first hit with t > t_min of ray k with
        primitive prims[k]; ``np.inf`` where there is none.  origins and
        directions are (M, 3); prims is (M,) int.  Directions are unit length
        in the world but not in a transformed object's own space (see
        :mod:`whitted.geometry.transform`), so no routine may rely on it."""

    @abstractmethod
    def normals(self, points: np.ndarray, prims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(geometric, shading) unit normals at hit points (M, 3) on prims (M,).

        Both are the shape's own orientation (outward for closed shapes), not
        yet turned to face the ray; the shading normal differs from the
        geometric one only where vertex normals are interpolated."""

    @abstractmethod
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lo, hi) of every primitive, each (P, 3);
        infinite for unbounded primitives (planes)."""

    def surface_uv(self, points: np.ndarray, prims: np.ndarray) -> np.ndarray:
        """Texture coordinates (M, 2) of hit points on prims (for image
        textures), as Mitsuba's shape of the same kind defines them.  Shapes
        without a parameterisation give (0, 0)."""
        return np.zeros((len(points), 2))

    def planar_uv(self, prims: np.ndarray) -> np.ndarray:
        """Which prims' :meth:`surface_uv` are planar coordinates in scene units
        (a plane's, which an image texture divides by its ``uv_scale``) rather than
        a parameterisation over [0, 1]: none, but for planes."""
        return np.zeros(len(prims), bool)

    def edge_distance(self, points: np.ndarray, directions: np.ndarray, prims: np.ndarray) -> np.ndarray:
        """How far inside its silhouette the ray (direction, through its hit
        point) meets the primitive, as seen along the ray (for the fake soft
        shadow's penumbra ramp).  Infinite where the shape has no edge (planes)."""
        return np.full(len(points), np.inf)
