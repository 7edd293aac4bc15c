"""Tessellation: the scene's shapes as triangles, for the pipeline.

The shapes are first compiled exactly as for the ray tracer
(:func:`whitted.geometry.build.compile_shapes`: same validation, same
degenerate shapes dropped, NFF patches fanned into triangles with their
vertex normals), then each kind becomes triangles:

* sphere: ``resolution`` slices around its (world y) axis and
  ``resolution // 2`` stacks (gluSphere), vertices on the sphere, normals
  exact at the vertices;
* cone / cylinder: the side in ``resolution`` slices, one stack (the side
  is a ruled surface, so each quad is flat), exact normals ``radial - k
  axis`` at the vertices; a closed one (``closed = true``) also gets its two
  end caps, fans facing out along the axis (NFF ``c`` cones are open);
* infinite plane: a square of half-side ``plane_extent`` centred where the
  eye projects onto it (its far edge is then so far that it lies within a
  fraction of a pixel of the horizon);
* box: two triangles per face; triangle, patch, mesh face: itself;
* polygon (convex or concave): a fan from its first vertex, drawn as one
  primitive by the even-odd rule -- a pixel is inside when an odd number of
  fan triangles cover it, which is the crossing test of the ray tracer (the
  stencil-buffer method for concave polygons, done per pixel at once).

Every triangle carries per-corner *geometric* normals (the exact surface
normal for spheres and cones, the face normal for flat shapes -- what the
ray tracer's ``n_geom`` is, used by the checker texture), per-corner
*shading* normals (patch and mesh vertex normals), a *facing* normal that
decides which side is the front (the polygon's Newell normal for polygon
fans, the face normal otherwise), its material, object and primitive
number.  Triangles are in scene object order, the order they are drawn in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted.geometry.box import BoxGroup
from whitted.geometry.build import compile_shapes, nondegenerate_triangles
from whitted.geometry.cone import ConeGroup
from whitted.geometry.disk import DiskGroup, RectangleGroup
from whitted.geometry.plane import PlaneGroup
from whitted.geometry.polygon import PolygonGroup
from whitted.geometry.sphere import SphereGroup
from whitted.geometry.transform import TransformedGroup
from whitted.geometry.triangle import TriangleGroup
from whitted.scene.matrices import apply_normal, apply_point
from whitted.tessellation import fan
from whitted.vector import cross, dot, normalize

DEFAULT_RESOLUTION = 32


@dataclass
class TriangleMesh:
    """A triangle soup with what the pipeline needs per triangle."""

    positions: np.ndarray  # (T, 3, 3) world coordinates
    geometric: np.ndarray  # (T, 3, 3) per-corner geometric normals (unit)
    shading: np.ndarray  # (T, 3, 3) per-corner shading normals (unit)
    facing: np.ndarray  # (T, 3) unit normal whose side is the front
    obj: np.ndarray  # (T,) object index in scene.objects
    prim: np.ndarray  # (T,) primitive number (a polygon's fan triangles share one)
    even_odd: np.ndarray  # (T,) bool: filled by the even-odd rule with its primitive
    material: np.ndarray | None = None  # (T,) material index, set by the caller

    def __len__(self) -> int:
        return len(self.obj)

    @property
    def winding(self) -> np.ndarray:
        """+1 where the vertex order turns counter-clockwise seen from the
        front side (the facing normal's), -1 where it turns the other way."""
        turn = cross(self.positions[:, 1] - self.positions[:, 0], self.positions[:, 2] - self.positions[:, 0])
        return np.where(dot(turn, self.facing) >= 0.0, 1.0, -1.0)

    def take(self, index) -> "TriangleMesh":
        return TriangleMesh(self.positions[index], self.geometric[index], self.shading[index], self.facing[index],
                            self.obj[index], self.prim[index], self.even_odd[index],
                            None if self.material is None else self.material[index])

    @classmethod
    def concatenate(cls, meshes: list["TriangleMesh"]) -> "TriangleMesh":
        meshes = [m for m in meshes if len(m)]
        if not meshes:
            return empty_mesh()
        material = None if any(m.material is None for m in meshes) else np.concatenate([m.material for m in meshes])
        return cls(*(np.concatenate([getattr(m, k) for m in meshes]) for k in
                     ("positions", "geometric", "shading", "facing", "obj", "prim", "even_odd")), material)


def empty_mesh() -> TriangleMesh:
    z3 = np.zeros((0, 3, 3))
    i = np.zeros(0, dtype=np.int64)
    return TriangleMesh(z3, z3.copy(), z3.copy(), np.zeros((0, 3)), i, i.copy(), np.zeros(0, dtype=bool))


def _flat(positions, obj, facing=None, shading=None, even_odd=False, prim_key=None) -> TriangleMesh:
    """Triangles (T, 3, 3) with face normals as geometric normals."""
    face = normalize(cross(positions[:, 1] - positions[:, 0], positions[:, 2] - positions[:, 0]))
    facing = face if facing is None else facing
    geometric = np.repeat(face[:, None, :], 3, axis=1)
    shading = geometric if shading is None else shading
    n = len(positions)
    prim = np.arange(n) if prim_key is None else prim_key
    return TriangleMesh(positions, geometric, shading, facing, np.asarray(obj, dtype=np.int64).reshape(n),
                        np.asarray(prim, dtype=np.int64), np.full(n, bool(even_odd)))


def _curved(positions, normals, obj) -> TriangleMesh:
    """Triangles of a curved surface: the exact normals at the corners are
    both geometric and shading normals; each triangle is wound so that its
    face normal agrees with them (outward)."""
    turn = cross(positions[:, 1] - positions[:, 0], positions[:, 2] - positions[:, 0])
    backwards = dot(turn, normals.sum(axis=1)) < 0.0
    positions, normals = positions.copy(), normals.copy()
    positions[backwards] = positions[backwards][:, ::-1]
    normals[backwards] = normals[backwards][:, ::-1]
    face = normalize(np.where(backwards[:, None], -turn, turn))
    n = len(positions)
    return TriangleMesh(positions, normals, normals.copy(), face, np.asarray(obj, dtype=np.int64).reshape(n),
                        np.arange(n), np.zeros(n, dtype=bool))


def _grid_triangles(points, normals):
    """Quads of a (..., rows + 1, cols + 1, 3) grid of points as triangles:
    (a, b, c) and (a, c, d) for a quad a=(i, j), b=(i+1, j), c=(i+1, j+1), d=(i, j+1)."""
    a, b = points[..., :-1, :-1, :], points[..., 1:, :-1, :]
    c, d = points[..., 1:, 1:, :], points[..., :-1, 1:, :]
    na, nb = normals[..., :-1, :-1, :], normals[..., 1:, :-1, :]
    nc, nd = normals[..., 1:, 1:, :], normals[..., :-1, 1:, :]
    tris = np.stack([np.stack([a, b, c], axis=-2), np.stack([a, c, d], axis=-2)], axis=-3)
    norms = np.stack([np.stack([na, nb, nc], axis=-2), np.stack([na, nc, nd], axis=-2)], axis=-3)
    return tris, norms


def _keep_nondegenerate(mesh: TriangleMesh) -> TriangleMesh:
    """Drop the triangles the ray tracer drops (geometry.build.nondegenerate_triangles)."""
    p = mesh.positions
    return mesh.take(np.flatnonzero(nondegenerate_triangles(p[:, 0], p[:, 1], p[:, 2])))


def sphere_triangles(centers, radii, obj, resolution: int = DEFAULT_RESOLUTION) -> TriangleMesh:
    """UV spheres (gluSphere): ``resolution`` slices, ``resolution // 2``
    stacks, poles on the world y axis."""
    slices, stacks = max(3, int(resolution)), max(2, int(resolution) // 2)
    theta = np.pi * np.arange(stacks + 1) / stacks
    phi = 2.0 * np.pi * np.arange(slices + 1) / slices
    st, ct = np.sin(theta), np.cos(theta)
    st[[0, -1]], ct[[0, -1]] = 0.0, [1.0, -1.0]  # exact poles
    sp, cp = np.sin(phi), np.cos(phi)
    sp[-1], cp[-1] = sp[0], cp[0]  # the seam closes exactly
    unit = np.stack([st[:, None] * cp[None, :], np.broadcast_to(ct[:, None], (stacks + 1, slices + 1)),
                     st[:, None] * sp[None, :]], axis=-1)  # (stacks+1, slices+1, 3)
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    points = centers[:, None, None, :] + radii[:, None, None, None] * unit[None]
    normals = np.broadcast_to(unit[None], points.shape)
    tris, norms = _grid_triangles(points, normals)
    per = tris.shape[1] * tris.shape[2] * tris.shape[3]
    obj = np.repeat(np.asarray(obj, dtype=np.int64), per)
    return _keep_nondegenerate(_curved(tris.reshape(-1, 3, 3), norms.reshape(-1, 3, 3), obj))


def _perpendiculars(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors u, v with (u, v, axis) orthonormal, for each axis (M, 3)."""
    helper = np.where((np.abs(axes[:, 0]) < 0.9)[:, None], [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    u = normalize(cross(axes, helper))
    return u, cross(axes, u)


def cone_triangles(bases, base_radii, apexes, apex_radii, obj, resolution: int = DEFAULT_RESOLUTION,
                   closed=None) -> TriangleMesh:
    """Cones and cylinders: the side in ``resolution`` slices.  At a ring
    of radius 0 (a sharp apex) each slice's corner takes the normal half-way
    between its two sides.  Where ``closed`` (per cone; default none), each
    end ring of radius > 0 is also closed by its cap: a fan from the ring's
    centre through the side's own ring corners (no crack between them),
    facing out along the axis (-axis at the base, +axis at the apex), as the
    ray tracer's closed cones have them."""
    slices = max(3, int(resolution))
    bases = np.asarray(bases, dtype=np.float64).reshape(-1, 3)
    apexes = np.asarray(apexes, dtype=np.float64).reshape(-1, 3)
    r = np.stack([np.asarray(base_radii, dtype=np.float64).reshape(-1),
                  np.asarray(apex_radii, dtype=np.float64).reshape(-1)], axis=1)  # (M, 2)
    axis = apexes - bases
    height = np.linalg.norm(axis, axis=1)
    axis = axis / height[:, None]
    slope = (r[:, 1] - r[:, 0]) / height
    u, v = _perpendiculars(axis)
    phi = 2.0 * np.pi * np.arange(slices + 1) / slices
    mid = phi[:-1] + np.pi / slices
    # per slice j, corners at angle phi_j and phi_j+1 on each ring (M, ring, slice, side)
    angle = np.stack([phi[:-1], phi[1:]], axis=-1)[None, None]  # (1, 1, S, 2)
    sharp = (r == 0.0)[:, :, None, None]
    normal_angle = np.where(sharp, mid[None, None, :, None], angle)
    ends = np.stack([bases, apexes], axis=1)  # (M, 2, 3)

    def radial(a):
        return np.cos(a)[..., None] * u[:, None, None, None, :] + np.sin(a)[..., None] * v[:, None, None, None, :]

    points = ends[:, :, None, None, :] + r[:, :, None, None, None] * radial(np.broadcast_to(angle, sharp.shape[:2] + angle.shape[2:]))
    normals = normalize(radial(normal_angle) - slope[:, None, None, None, None] * axis[:, None, None, None, :])
    # corners: a = base phi_j, b = base phi_j+1, c = apex phi_j+1, d = apex phi_j
    a, b, c, d = points[:, 0, :, 0], points[:, 0, :, 1], points[:, 1, :, 1], points[:, 1, :, 0]
    na, nb, nc, nd = normals[:, 0, :, 0], normals[:, 0, :, 1], normals[:, 1, :, 1], normals[:, 1, :, 0]
    tris = np.stack([np.stack([a, b, c], axis=-2), np.stack([a, c, d], axis=-2)], axis=2)  # (M, S, 2, 3, 3)
    norms = np.stack([np.stack([na, nb, nc], axis=-2), np.stack([na, nc, nd], axis=-2)], axis=2)
    objects = np.asarray(obj, dtype=np.int64).reshape(-1)
    side = _curved(tris.reshape(-1, 3, 3), norms.reshape(-1, 3, 3), np.repeat(objects, 2 * slices))
    closed = np.zeros(len(bases), bool) if closed is None else np.asarray(closed, bool).reshape(-1)
    caps = []
    for end, centre, out, (p, q) in ((0, bases, -axis, (b, a)), (1, apexes, axis, (d, c))):
        which = np.flatnonzero(closed & (r[:, end] > 0.0))
        if len(which) == 0:
            continue
        fan_ = np.stack([np.repeat(centre[which][:, None], slices, axis=1), p[which], q[which]], axis=2)  # (m, S, 3, 3)
        facing = np.repeat(out[which], slices, axis=0)
        part = _flat(fan_.reshape(-1, 3, 3), np.repeat(objects[which], slices), facing=facing)
        inward = dot(part.geometric[:, 0], facing) < 0.0  # wound the other way: turned to face out
        part.positions[inward] = part.positions[inward][:, ::-1]
        part.geometric[inward] = -part.geometric[inward]
        part.prim = part.prim + len(side) + sum(len(c) for c in caps)  # numbered after the side's triangles
        caps.append(part)
    return _keep_nondegenerate(TriangleMesh.concatenate([side] + caps))


def plane_triangles(normals, offsets, obj, eye, extent: float) -> TriangleMesh:
    """Infinite planes n . p + d = 0 as squares of half-side ``extent``
    centred at the eye's foot on each plane (two triangles, facing n)."""
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    offsets = np.asarray(offsets, dtype=np.float64).reshape(-1)
    foot = eye[None, :] - (dot(normals, eye[None, :]) + offsets)[:, None] * normals
    u, v = _perpendiculars(normals)
    u, v = extent * u, extent * v
    corners = [foot - u - v, foot + u - v, foot + u + v, foot - u + v]  # counter-clockwise about n
    tris = np.stack([np.stack([corners[0], corners[1], corners[2]], axis=1),
                     np.stack([corners[0], corners[2], corners[3]], axis=1)], axis=1).reshape(-1, 3, 3)
    n = np.repeat(normals, 2, axis=0)
    mesh = _flat(tris, np.repeat(np.asarray(obj), 2))
    mesh.facing = n
    mesh.geometric = mesh.shading = np.repeat(n[:, None, :], 3, axis=1)
    return mesh


# the box's faces: (axis, side) with the four corners counter-clockwise seen from outside
_BOX_FACES = []
for _axis in range(3):
    for _side in (0, 1):
        _u, _v = (_axis + 1) % 3, (_axis + 2) % 3
        _quad = []
        for su, sv in ((0, 0), (1, 0), (1, 1), (0, 1)):
            c = [0, 0, 0]
            c[_axis], c[_u], c[_v] = _side, su, sv
            _quad.append(c)
        if _side == 0:
            _quad = _quad[::-1]
        _BOX_FACES.append(_quad)
_BOX_FACES = np.array(_BOX_FACES)  # (6, 4, 3) of 0/1: lo or hi on each axis


def box_triangles(lo, hi, obj) -> TriangleMesh:
    """Axis-aligned boxes: two triangles per face, wound outward."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
    corners = np.where(_BOX_FACES[None].astype(bool), hi[:, None, None, :], lo[:, None, None, :])  # (M, 6, 4, 3)
    tris = np.stack([corners[:, :, [0, 1, 2]], corners[:, :, [0, 2, 3]]], axis=2).reshape(-1, 3, 3)
    return _keep_nondegenerate(_flat(tris, np.repeat(np.asarray(obj), 12)))


def polygon_triangles(group: PolygonGroup) -> TriangleMesh:
    """Polygons as fans from their first vertex, one even-odd primitive each
    (a polygon with three vertices is an ordinary triangle).

    The ray caster intersects a polygon's Newell plane and tests the hit in
    the projection that drops the normal's dominant axis; the vertices are
    moved along that axis onto the plane, so that a polygon that is not
    quite planar covers the same points here as there."""
    v = group.vertices.copy()  # (P, K, 3), padded by repeating the last vertex
    n, d = group.plane_normals, group.offsets
    rows = np.arange(len(v))
    k = np.argmax(np.abs(n), axis=1)
    others = (v * n[:, None, :]).sum(axis=2) - v[rows, :, k] * n[rows, k][:, None]
    v[rows, :, k] = -(d[:, None] + others) / n[rows, k][:, None]
    triangles = fan(v.shape[1])
    tris = v[:, triangles]  # (P, K-2, 3, 3)
    count = len(triangles)
    newell = np.repeat(group.plane_normals, count, axis=0)
    geometric = np.repeat(newell[:, None, :], 3, axis=1)
    prim = np.repeat(np.arange(len(v)), count)
    mesh = TriangleMesh(tris.reshape(-1, 3, 3), geometric, geometric.copy(), newell,
                        np.repeat(group.object_index, count), prim, np.repeat(group.counts > 3, count))
    return _keep_nondegenerate(mesh)


def triangle_triangles(group: TriangleGroup) -> TriangleMesh:
    """Triangles, patch fans and mesh faces: themselves, with their vertex normals."""
    tris = np.stack([group.v0, group.v1, group.v2], axis=1)
    face = group.face_normals
    geometric = np.repeat(face[:, None, :], 3, axis=1)
    n = len(tris)
    return TriangleMesh(tris, geometric, group.vertex_normals.copy(), face.copy(), group.object_index.copy(),
                        np.arange(n), np.zeros(n, dtype=bool))


def unit_flat_triangles(obj, resolution: int, disk: bool) -> TriangleMesh:
    """Unit disks (a fan of ``resolution`` segments) or unit rectangles (two
    triangles) in the plane z = 0, one per object, facing +z."""
    obj = np.asarray(obj, dtype=np.int64)
    if disk:
        phi = 2.0 * np.pi * np.arange(resolution + 1) / resolution
        rim = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
        one = np.stack([np.zeros((resolution, 3)), rim[:-1], rim[1:]], axis=1)
    else:
        c = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
        one = np.stack([c[[0, 1, 2]], c[[0, 2, 3]]])
    tris = np.tile(one, (len(obj), 1, 1))
    return _flat(tris, np.repeat(obj, len(one)), facing=np.tile([0.0, 0.0, 1.0], (len(tris), 1)),
                 even_odd=False, prim_key=np.repeat(np.arange(len(obj)), len(one)))


def transformed_triangles(group: TransformedGroup, eye, resolution: int, plane_extent: float) -> TriangleMesh:
    """The inner group tessellated in object space, then placed: corners by
    each object's matrix, normals by its inverse transpose."""
    mesh = tessellate_groups([group.inner], eye, resolution, plane_extent)
    slot = dict(zip(group.object_index.tolist(), group.which.tolist()))
    out = []
    for o in np.unique(mesh.obj):  # objects, not triangles
        part = mesh.take(np.flatnonzero(mesh.obj == o))
        m = group.matrices[slot[int(o)]]
        part.positions = apply_point(m, part.positions.reshape(-1, 3)).reshape(-1, 3, 3)
        part.geometric = apply_normal(m, part.geometric.reshape(-1, 3)).reshape(-1, 3, 3)
        part.shading = apply_normal(m, part.shading.reshape(-1, 3)).reshape(-1, 3, 3)
        part.facing = apply_normal(m, part.facing)
        out.append(part)
    return TriangleMesh.concatenate(out)


def scene_scale(scene, groups) -> float:
    """A length typical of the scene: the eye's distance to what it looks at,
    or to the farthest corner of the bounded shapes if that is more."""
    eye = np.asarray(scene.camera.eye, dtype=np.float64)
    scale = float(np.linalg.norm(scene.camera.look_at - eye))
    for g in groups:
        lo, hi = g.bounds()
        finite = np.all(np.isfinite(lo), axis=1) & np.all(np.isfinite(hi), axis=1)
        if finite.any():
            corners = np.concatenate([lo[finite], hi[finite]])
            scale = max(scale, float(np.max(np.linalg.norm(corners - eye, axis=1))))
    return scale


def tessellate_groups(groups, eye, resolution: int = DEFAULT_RESOLUTION, plane_extent: float = 1.0) -> TriangleMesh:
    """The compiled primitive groups as one mesh, in object order (primitive
    numbers renumbered so that they increase along it)."""
    parts = []
    for g in groups:
        if isinstance(g, SphereGroup):
            parts.append(sphere_triangles(g.centers, g.radii, g.object_index, resolution))
        elif isinstance(g, ConeGroup):
            parts.append(cone_triangles(g.bases, g.base_radii, g.apexes, g.apex_radii, g.object_index, resolution,
                                        g.closed))
        elif isinstance(g, PlaneGroup):
            parts.append(plane_triangles(g.plane_normals, g.offsets, g.object_index, eye, plane_extent))
        elif isinstance(g, BoxGroup):
            parts.append(box_triangles(g.lo, g.hi, g.object_index))
        elif isinstance(g, PolygonGroup):
            parts.append(polygon_triangles(g))
        elif isinstance(g, TriangleGroup):
            parts.append(triangle_triangles(g))
        elif isinstance(g, DiskGroup):
            parts.append(unit_flat_triangles(g.object_index, resolution, disk=True))
        elif isinstance(g, RectangleGroup):
            parts.append(unit_flat_triangles(g.object_index, resolution, disk=False))
        elif isinstance(g, TransformedGroup):
            parts.append(transformed_triangles(g, eye, resolution, plane_extent))
        else:
            raise TypeError(f"no tessellation for {type(g).__name__}")
    # each part numbers its primitives from 0: make (part, prim) one number
    offset = 0
    for m in parts:
        if len(m):
            m.prim = m.prim + offset
            offset = int(m.prim.max()) + 1
    mesh = TriangleMesh.concatenate(parts)
    order = np.lexsort((mesh.prim, mesh.obj))  # object order, primitives kept together
    mesh = mesh.take(order)
    # renumber primitives 0, 1, 2, ... in drawing order
    if len(mesh):
        new = np.ones(len(mesh), dtype=np.int64)
        new[1:] = mesh.prim[1:] != mesh.prim[:-1]
        new[0] = 0
        mesh.prim = np.cumsum(new)
    return mesh


def tessellate_scene(scene, resolution: int = DEFAULT_RESOLUTION, plane_extent: float | None = None,
                     groups=None) -> TriangleMesh:
    """Every object of the scene as triangles (see the module docstring).
    ``plane_extent`` defaults to 10^4 times :func:`scene_scale`."""
    s = scene.settings
    if groups is None:
        groups = compile_shapes(scene.objects, sphere_test=s.sphere_test, polygon_test=s.polygon_test)
    if plane_extent is None:
        plane_extent = 1e4 * scene_scale(scene, groups)
    return tessellate_groups(groups, np.asarray(scene.camera.eye, dtype=np.float64), resolution, plane_extent)
