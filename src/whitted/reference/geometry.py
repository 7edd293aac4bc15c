"""The project's scene, described in Mitsuba's terms (no Mitsuba needed here).

:func:`plan_scene` turns a :class:`whitted.scene.model.Scene` into plain
data: Mitsuba plugin descriptions for the sensor, the lights, the materials
and the shapes, with every shape Mitsuba has no exact counterpart for turned
into a triangle mesh.  :mod:`whitted.reference.convert` builds a Mitsuba
scene from the plan (meshes with ``mi.Mesh``), :mod:`whitted.reference.export`
writes it as Mitsuba XML (meshes as PLY files).

How each shape is represented:

============  ==============================================================
sphere        ``sphere`` (exact)
cylinder      triangles like a cone (EXACT_CYLINDERS = True: Mitsuba's own
              ``cylinder``, exact in shape but less precise in float32)
plane         triangles: a square of half side PLANE_EXTENT * (scene size),
              as concentric rings (Mitsuba has no infinite plane: the far
              horizon is cut off; rings keep float32 hit points exact)
polygon       triangles (ear clipping; exact, flat, convex or concave),
              twice with different diagonals (Mitsuba's triangle test is
              not watertight; see cover_polygon)
triangle      triangles (exact)
patch         triangle fan (0, j, j + 1) with the vertex normals (exact:
              the same fan and interpolation as the tracer)
box           12 triangles, outward winding (exact)
cone          TESSELLATION segments round, vertex normals from the exact
              cone (an approximation: the silhouette is a polygon)
mesh          triangles, with its vertex normals if it has them (exact)
============  ==============================================================

All triangles of one material (and one kind of shading: flat or smooth) go
into one mesh, so a scene with thousands of polygons is a handful of
Mitsuba shapes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from whitted.geometry.plane import plane_axes
from whitted.scene import matrices
from whitted.scene.model import (
    Box,
    Checker,
    ClassicMaterial,
    Cone,
    DirectionalLight,
    Disk,
    ImageTexture,
    Mesh,
    Patch,
    Pattern,
    PhysicalMaterial,
    Plane,
    PointLight,
    Polygon,
    Rectangle,
    Scene,
    Sphere,
    SpotLight,
    Triangle,
)
from whitted.tessellation import box_triangles, fan, newell_normal

TESSELLATION = 512  # segments round a cone
CONE_RINGS = 32  # most bands along a cone's axis
# Mitsuba's own ``cylinder`` loses up to 7e-5 of the radius in float32 (measured:
# 20 times the sphere's error), which chains of mirror bounces between cylinders
# (SPD rings) amplify into visible differences; a 512-segment mesh with the exact
# normals at its vertices agrees better (rings_s1 at 256x256: 51 pixels over the
# tolerance instead of 150).  True: use Mitsuba's cylinder anyway.
EXACT_CYLINDERS = False
PLANE_EXTENT = 1.0e4  # half side of a plane's square, in units of the scene's size

TESSELLATED = ("polygon", "triangle", "patch", "box", "cone", "mesh", "plane")
APPROXIMATED = (Cone, Plane)  # shapes the Mitsuba side has only approximately (see approximation_notes)

# Where secondary and shadow rays start.  The project's tracer (trace/optics.py,
# offset_origin) moves them off the surface along the *shading* normal;
# Mitsuba's spawn_ray along the *geometric* normal, on the side the ray goes.
# The two differ only where an interpolated normal bends far from the face
# (prim_patch, mesh_torus): there a mirror ray can point below the face and
# re-hit it in the tracer, but not in Mitsuba.  The contract is silent, so
# the harness follows the tracer; set "geometric" if the tracer adopts spawn_ray.
OFFSET = "shading"


@dataclass
class MeshPart:
    """Triangles of one material: vertices (V, 3), faces (F, 3), optional normals (V, 3)."""

    name: str
    material: str
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    texcoords: np.ndarray | None = None  # (V, 2) Mitsuba's (u, v), for image textures


@dataclass
class Plan:
    """A scene as Mitsuba plugins, in plain data."""

    sensor: dict
    integrator: dict
    materials: dict  # id -> bsdf description (nested dicts, "rgb" and "checker" leaves)
    lights: dict  # id -> emitter description
    shapes: list  # dicts: sphere, cylinder (with "material")
    meshes: list[MeshPart]
    background: np.ndarray | None = None
    notes: list[str] = field(default_factory=list)
    # Mitsuba shapegroups: id -> (shapes, meshes) in the group's own space, placed by
    # instances (group name, 4x4 to_world); ids are "group_" + the scene's group name
    shapegroups: dict = field(default_factory=dict)
    instances: list = field(default_factory=list)
    material_of: dict = field(default_factory=dict)  # BSDF id -> the scene material it is made from


def rgb(value) -> dict:
    return {"type": "rgb", "value": [float(v) for v in np.asarray(value, dtype=np.float64).reshape(3)]}


def safe_id(name: str, taken: set) -> str:
    """A Mitsuba id (letters, digits, _) from a name, unique in ``taken``."""
    base = re.sub(r"[^A-Za-z0-9_]", "_", name) or "x"
    if base[0].isdigit():
        base = "_" + base
    out, k = base, 1
    while out in taken:
        k += 1
        out = f"{base}_{k}"
    taken.add(out)
    return out


# --------------------------------------------------------------------------
# materials and lights
# --------------------------------------------------------------------------


def _texture(colour, texture, to_pattern=None):
    if texture is None:
        return rgb(colour)
    if isinstance(texture, Pattern):
        # the project's whitted_pattern: world point -> pattern space by one 3x4 matrix
        return {"type": "whitted_pattern", "kind": texture.kind, "color_a": [float(v) for v in texture.color_a],
                "color_b": [float(v) for v in texture.color_b],
                "to_pattern": ", ".join(repr(float(v)) for v in np.asarray(to_pattern)[:3].ravel())}
    if isinstance(texture, ImageTexture):
        # Mitsuba's bitmap: sRGB PNGs decoded to linear, bilinear, repeating (as whitted.textures)
        return {"type": "bitmap", "filename": str(texture.file), "filter_type": "bilinear", "wrap_mode": "repeat"}
    if not isinstance(texture, Checker):
        raise ValueError(f"texture {type(texture).__name__} has no Mitsuba counterpart here")
    return {"type": "whitted_checker", "color_a": [float(v) for v in texture.color_a],
            "color_b": [float(v) for v in texture.color_b], "size": float(texture.size)}


def bsdf_of(material, to_pattern=None) -> dict:
    """The Mitsuba BSDF of a material (``to_pattern``: the world-to-pattern
    matrix of the object it is on, for a solid pattern)."""
    if isinstance(material, ClassicMaterial):
        return {
            "type": "phong",
            "color": _texture(material.color, material.texture, to_pattern),
            "ka": float(material.ka), "kd": float(material.kd), "ks": float(material.ks),
            "shininess": float(material.shininess), "coef_refl": float(material.coef_refl),
            "coef_trans": float(material.coef_trans), "ior": float(material.ior),
        }
    assert isinstance(material, PhysicalMaterial)
    if material.kind == "diffuse":
        return {"type": "twosided", "bsdf": {"type": "diffuse",
                                             "reflectance": _texture(material.reflectance, material.texture,
                                                                     to_pattern)}}
    if material.kind == "mirror":
        return {"type": "twosided", "bsdf": {"type": "conductor", "material": "none",
                                             "specular_reflectance": rgb(material.specular_reflectance)}}
    return {"type": "dielectric", "int_ior": float(material.int_ior), "ext_ior": float(material.ext_ior)}


def integrator_of(scene: Scene, falloff_ids: list[str]) -> dict:
    s = scene.settings
    depth = s.max_depth if s.stage == "full" else 0
    integrator = {"type": "whitted", "max_depth": int(depth) + 1, "model": s.model}
    if OFFSET != "geometric":
        integrator["offset"] = OFFSET
    if s.stage == "local":
        integrator["shadows"] = False
    if s.min_weight > 0.0:
        integrator["min_weight"] = float(s.min_weight)
    if s.model == "classic":
        ambient = np.asarray(s.ambient, dtype=np.float64) + sum(
            (np.asarray(l.ambient, dtype=np.float64) for l in scene.lights), np.zeros(3))
        integrator["ambient"] = [float(v) for v in ambient]
        if falloff_ids:
            integrator["falloff"] = ",".join(falloff_ids)
    return integrator


def sensor_of(scene: Scene, far_clip: float) -> dict:
    cam, s = scene.camera, scene.settings
    return {
        "type": "perspective",
        "fov": cam.fov_x_edges(s.width, s.height),
        "fov_axis": "x",
        "near_clip": 1e-2,
        "far_clip": float(far_clip),
        "look_at": (np.asarray(cam.eye, float), np.asarray(cam.look_at, float), np.asarray(cam.up, float)),
        "film": {"type": "hdrfilm", "width": int(s.width), "height": int(s.height),
                 "rfilter": {"type": "box"}, "pixel_format": "rgb", "component_format": "float32"},
    }


# --------------------------------------------------------------------------
# shapes
# --------------------------------------------------------------------------


def triangulate_polygon(vertices: np.ndarray) -> np.ndarray:
    """Triangles (T, 3) of vertex indices covering a planar polygon, convex or
    concave, wound like the polygon (ear clipping; a fan if that fails)."""
    k = len(vertices)
    if k == 3:
        return np.array([[0, 1, 2]])
    n = newell_normal(vertices[None])[0]
    drop = int(np.argmax(np.abs(n)))
    axes = [a for a in range(3) if a != drop]
    p = vertices[:, axes]
    # orientation of the projection: make it counter-clockwise for the ear test
    area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    ccw = area > 0

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    order = list(range(k)) if ccw else list(range(k))[::-1]
    scale = max(np.ptp(p[:, 0]), np.ptp(p[:, 1]), 1e-300) ** 2
    tris = []
    guard = 0
    while len(order) > 3 and guard < 4 * k * k:
        guard += 1
        m = len(order)
        clipped = False
        for i in range(m):
            a, b, c = order[i - 1], order[i], order[(i + 1) % m]
            if cross(p[a], p[b], p[c]) <= 1e-14 * scale:
                continue  # reflex or flat corner
            inside = False
            for j in order:
                if j in (a, b, c):
                    continue
                if (cross(p[a], p[b], p[j]) >= 0 and cross(p[b], p[c], p[j]) >= 0
                        and cross(p[c], p[a], p[j]) >= 0) and not np.array_equal(p[j], p[a]) \
                        and not np.array_equal(p[j], p[b]) and not np.array_equal(p[j], p[c]):
                    inside = True
                    break
            if not inside:
                tris.append((a, b, c))
                del order[i]
                clipped = True
                break
        if not clipped:
            # only flat corners left (collinear vertices): drop one and go on
            flat = [i for i in range(m)
                    if abs(cross(p[order[i - 1]], p[order[i]], p[order[(i + 1) % m]])) <= 1e-14 * scale]
            if not flat:
                return fan(k)
            del order[flat[0]]
    if len(order) == 3:
        tris.append(tuple(order))
    tris = np.array(tris, dtype=np.int64).reshape(-1, 3)
    if not ccw:
        tris = tris[:, ::-1]  # back to the polygon's own winding
    return tris


def cover_polygon(vertices: np.ndarray) -> np.ndarray:
    """Triangles covering a polygon *twice*, with different diagonals.

    Mitsuba's ray-triangle test (Embree) is not watertight: a ray through a
    shared diagonal can slip between the two triangles.  SPD scenes are
    symmetric and their eyes often lie in the plane of such a diagonal, so a
    whole line of pixels would miss a floor.  A second triangulation, started
    one vertex further on, covers the first one's diagonals (same plane, same
    normal, same material: which copy is hit changes nothing)."""
    first = triangulate_polygon(vertices)
    k = len(vertices)
    if k == 3:
        return first
    shift = (np.arange(k) + 1) % k
    second = shift[triangulate_polygon(vertices[shift])]
    return np.concatenate([first, second])


def cone_triangles(cone: Cone, segments: int = TESSELLATION):
    """Open cone as triangles with the exact outward normals at the vertices.

    ``segments`` round, and rings along the axis (up to CONE_RINGS, more the
    more the radius changes): on a band whose two radii differ a lot, the
    normals interpolated across a triangle stray from the true ones; with
    narrow bands they stay within about 1e-4 rad."""
    base, apex = np.asarray(cone.base, float), np.asarray(cone.apex, float)
    axis = apex - base
    h = np.linalg.norm(axis)
    a = axis / h
    helper = np.eye(3)[int(np.argmin(np.abs(a)))]
    u = np.cross(a, helper)
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    r0, r1 = float(cone.base_radius), float(cone.apex_radius)
    k = (r1 - r0) / h
    rings = int(np.clip(np.ceil(CONE_RINGS * abs(r1 - r0) / max(r0, r1)), 1, CONE_RINGS))
    phi = 2.0 * np.pi * np.arange(2 * segments + 1) / (2 * segments)  # vertex and mid-segment angles
    radial = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v
    normal = radial - k * a
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    i = 2 * np.arange(segments)  # index of a segment's first angle in phi
    vertices, normals, faces = [], [], []
    count = 0
    for ring in range(rings):
        s0, s1 = ring / rings, (ring + 1) / rings
        c0, c1 = base + s0 * axis, base + s1 * axis
        q0, q1 = r0 + (r1 - r0) * s0, r0 + (r1 - r0) * s1
        b0, b1 = c0 + q0 * radial[i], c0 + q0 * radial[i + 2]
        t0, t1 = c1 + q1 * radial[i], c1 + q1 * radial[i + 2]
        nb0, nb1, nt0, nt1 = normal[i], normal[i + 2], normal[i], normal[i + 2]
        if q0 == 0.0:  # a sharp end: each segment's point gets its mid-angle normal
            nb0 = nb1 = normal[i + 1]
        if q1 == 0.0:
            nt0 = nt1 = normal[i + 1]
        vertices.append(np.stack([b0, b1, t1, t0], axis=1).reshape(-1, 3))
        normals.append(np.stack([nb0, nb1, nt1, nt0], axis=1).reshape(-1, 3))
        q = count + 4 * np.arange(segments)[:, None]
        if q0 > 0.0:  # (b0, b1, t1): collapses when the bottom edge does
            faces.append(q + [0, 1, 2])
        if q1 > 0.0:  # (b0, t1, t0): collapses when the top edge does
            faces.append(q + [0, 2, 3])
        count += 4 * segments
    return np.concatenate(vertices), np.concatenate(normals), np.concatenate(faces)


def sphere_triangles(segments: int = TESSELLATION):
    """The unit sphere as a longitude/latitude mesh (``segments`` round,
    half as many from pole to pole) with the exact normals at the vertices."""
    rings = max(segments // 2, 2)
    theta = np.pi * np.arange(rings + 1) / rings
    phi = 2.0 * np.pi * np.arange(segments + 1) / segments
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    v = np.stack([st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (rings + 1, segments + 1))], axis=-1)
    v = v.reshape(-1, 3)
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c, d = idx[1:, :-1], idx[1:, 1:]
    # (a, d, b) collapses at the top pole (a = b), (a, c, d) at the bottom one (c = d)
    faces = np.concatenate([np.stack([a, c, d], -1)[:-1].reshape(-1, 3),
                            np.stack([a, d, b], -1)[1:].reshape(-1, 3)])
    return v, v.copy(), faces


def spot_of(light: SpotLight) -> dict:
    """Mitsuba's ``spot``: at the origin looking down +z in its own space, placed by to_world."""
    position = np.asarray(light.position, float)
    direction = np.asarray(light.direction, float)
    up = np.eye(3)[int(np.argmin(np.abs(direction)))]
    return {"type": "spot", "intensity": rgb(light.intensity), "cutoff_angle": float(light.cutoff_angle),
            "beam_width": float(light.beam_width),
            "to_world": matrices.look_at(position, position + direction, up).tolist()}


def plane_rings(centre, normal, inner: float, outer: float) -> tuple[np.ndarray, np.ndarray]:
    """A square of half side ``outer`` in the plane, as concentric square rings
    whose sizes double from ``inner``: each triangle's vertices are about as
    far from the centre as its points, so float32 hit points stay as exact as
    the ray itself (one huge quad would lose 1e-4 of its size everywhere)."""
    # the plane's own axes, (u, v, n) right-handed: triangles wound (u, v) face n
    u, v = (axis[0] for axis in plane_axes(np.asarray(normal, float)[None]))
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float)  # counter-clockwise in (u, v)
    sizes = [inner]
    while sizes[-1] < outer:
        sizes.append(sizes[-1] * 2.0)
    points, faces = [], []

    def square(size):
        base = len(points)
        for a, b in corners * size:
            points.append(centre + a * u + b * v)
        return base

    first = square(sizes[0])
    faces += [(first, first + 1, first + 2), (first, first + 2, first + 3)]
    prev = first
    for size in sizes[1:]:
        cur = square(size)
        for i in range(4):
            j = (i + 1) % 4
            faces += [(prev + i, cur + i, cur + j), (prev + i, cur + j, prev + j)]
        prev = cur
    return np.array(points), np.array(faces, dtype=np.int64)


def scene_size(scene: Scene) -> tuple[np.ndarray, float]:
    """Centre and radius of everything but the planes (and the eye)."""
    points = [np.asarray(scene.camera.eye, float)]
    for obj in scene.objects:
        s = obj.shape
        first = len(points)
        if isinstance(s, Sphere):
            points += [np.asarray(s.center) - s.radius, np.asarray(s.center) + s.radius]
        elif isinstance(s, (Polygon, Patch, Mesh)):
            v = np.asarray(s.vertices, float).reshape(-1, 3)
            if len(v):
                points += [v.min(axis=0), v.max(axis=0)]
        elif isinstance(s, Triangle):
            points += [np.asarray(s.v0), np.asarray(s.v1), np.asarray(s.v2)]
        elif isinstance(s, Box):
            points += [np.asarray(s.lo), np.asarray(s.hi)]
        elif isinstance(s, Cone):
            r = max(s.base_radius, s.apex_radius)
            points += [np.asarray(s.base) - r, np.asarray(s.base) + r, np.asarray(s.apex) - r, np.asarray(s.apex) + r]
        elif isinstance(s, (Disk, Rectangle)):
            points += [np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.0])]
        elif isinstance(s, Plane):
            points.append(np.asarray(s.point, float))
        if obj.transform is not None and len(points) > first:  # the box's corners under the transform
            p = np.array(points[first:], float)
            lo, hi = p.min(axis=0), p.max(axis=0)
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            points[first:] = list(matrices.apply_point(obj.transform, corners))
    p = np.array(points, dtype=float)
    lo, hi = p.min(axis=0), p.max(axis=0)
    return 0.5 * (lo + hi), max(float(np.linalg.norm(hi - lo)) * 0.5, 1.0)


def plan_scene(scene: Scene, tessellation: int = TESSELLATION) -> Plan:
    """The scene as Mitsuba plugin descriptions (see the module docstring)."""
    taken: set = set()
    materials = {}
    material_id = {}
    material_name = {}  # BSDF id -> scene material
    for name, m in scene.materials.items():
        if isinstance(m.texture, Pattern):
            continue  # one BSDF per object it is on (below): the pattern lives in the object's space
        mid = safe_id("mat_" + name, taken)
        material_id[name] = mid
        materials[mid] = bsdf_of(m)
        material_name[mid] = name

    def material_of(obj) -> str:
        m = scene.materials[obj.material]
        if not isinstance(m.texture, Pattern):
            return material_id[obj.material]
        to_object = np.eye(4) if obj.transform is None or m.texture.space == "world" else np.linalg.inv(obj.transform)
        mid = safe_id(f"mat_{obj.material}_{obj.name or 'object'}", taken)
        materials[mid] = bsdf_of(m, np.linalg.inv(m.texture.transform) @ to_object)
        material_name[mid] = obj.material
        return mid

    lights, falloff = {}, []
    for i, light in enumerate(scene.lights):
        lid = safe_id(light.name or f"light_{i + 1}", taken)
        if isinstance(light, PointLight):
            lights[lid] = {"type": "point", "position": [float(v) for v in light.position],
                           "intensity": rgb(light.intensity)}
            if scene.settings.model == "classic" and light.falloff:
                falloff.append(lid)
        elif isinstance(light, SpotLight):
            lights[lid] = spot_of(light)
            if scene.settings.model == "classic" and light.falloff:
                falloff.append(lid)
        elif isinstance(light, DirectionalLight):
            d = np.asarray(light.direction, float)
            lights[lid] = {"type": "directional", "direction": [float(v) for v in d / np.linalg.norm(d)],
                           "irradiance": rgb(light.intensity)}
        else:
            raise ValueError(f"light type {type(light).__name__} has no Mitsuba counterpart here")

    centre, radius = scene_size(scene)
    extent = PLANE_EXTENT * (radius + float(np.linalg.norm(centre)))
    notes = []

    def add_triangles(obj, v, f, n=None, uv=None):
        v = np.asarray(v, float)
        if obj.transform is not None:  # the object's own space to the world: points, normals by M^-T
            v = matrices.apply_point(obj.transform, v)
            if n is not None:
                n = matrices.apply_normal(obj.transform, n)
        key = (mid, n is not None, uv is not None)
        target.triangles.setdefault(key, []).append((v, np.asarray(f, np.int64), n, uv))

    def add_shape(obj, desc: dict, local: np.ndarray):
        """A Mitsuba shape placed by to_world = (object transform) (its own placement)."""
        m = local if obj.transform is None else np.asarray(obj.transform, float) @ local
        target.shapes.append({**desc, "to_world": m.tolist(), "material": mid})

    def place(obj):
        """Plan one object into the current target (the scene, or a shapegroup)."""
        nonlocal mid
        s = obj.shape
        mid = material_of(obj)
        if isinstance(s, Sphere):
            if s.radius <= 0:
                return
            if obj.transform is None:
                target.shapes.append({"type": "sphere", "center": [float(x) for x in s.center],
                                      "radius": float(s.radius), "material": mid})
                return
            local = matrices.compose([matrices.scaling(float(s.radius)), matrices.translation(s.center)])
            full = np.asarray(obj.transform, float) @ local
            if matrices.similarity(full) is not None:
                add_shape(obj, {"type": "sphere"}, local)
            else:
                # Mitsuba's sphere takes no uneven scale or shear: a fine mesh with the exact normals
                v, nn, f = sphere_triangles(tessellation)
                notes.append(f"{obj.name or 'a sphere'}: its transform scales unevenly or shears, which "
                             f"Mitsuba's sphere does not allow; written as a mesh of {len(f)} triangles with the "
                             "exact normals at the vertices (an approximation)")
                add_triangles(obj, matrices.apply_point(local, v), f, nn)
        elif isinstance(s, (Disk, Rectangle)):
            add_shape(obj, {"type": "disk" if isinstance(s, Disk) else "rectangle"}, np.eye(4))
        elif isinstance(s, Plane):
            n0 = np.asarray(s.normal, float)
            n0 = n0 / np.linalg.norm(n0)
            point0 = np.asarray(s.point, float)
            point, n = point0, n0
            if obj.transform is not None:
                point = matrices.apply_point(obj.transform, point0)
                n = matrices.apply_normal(obj.transform, n0)
            # centred where the scene's centre projects onto the plane
            foot = centre - np.dot(centre - point, n) * n
            v, f = plane_rings(foot, n, radius, extent)
            texture = getattr(scene.materials[obj.material], "texture", None)
            uv = None
            if isinstance(texture, ImageTexture):  # planar coordinates in object space, as PlaneGroup.surface_uv
                local = v if obj.transform is None else matrices.apply_point(np.linalg.inv(obj.transform), v)
                u_axis, v_axis = plane_axes(n0[None])
                w = local - np.dot(point0, n0) * n0
                uv = np.stack([w @ u_axis[0], w @ v_axis[0]], axis=1) / texture.uv_scale
            target.triangles.setdefault((mid, False, uv is not None), []).append((v, f, None, uv))
        elif isinstance(s, Cone):
            r0, r1 = float(s.base_radius), float(s.apex_radius)
            h = float(np.linalg.norm(np.asarray(s.apex, float) - s.base))
            if h <= 0.0 or max(r0, r1) <= 0.0:
                return
            if r0 == r1 and EXACT_CYLINDERS and obj.transform is None and not s.closed:
                target.shapes.append({"type": "cylinder", "p0": [float(x) for x in s.base],
                                      "p1": [float(x) for x in s.apex], "radius": r0, "material": mid})
            else:
                v, nn, f = cone_triangles(s, tessellation)
                add_triangles(obj, v, f, nn)
            if s.closed:  # the caps: Mitsuba disks, exact
                axis = (np.asarray(s.apex, float) - s.base) / h
                for point, r, out in ((s.base, r0, -axis), (s.apex, r1, axis)):
                    if r > 0.0:
                        add_shape(obj, {"type": "disk"}, matrices.compose(
                            [matrices.scaling(r), matrices.frame_z(out), matrices.translation(point)]))
        elif isinstance(s, Polygon):
            v = np.asarray(s.vertices, float)
            if len(v) >= 3:
                add_triangles(obj, v, cover_polygon(v))
        elif isinstance(s, Triangle):
            add_triangles(obj, np.array([s.v0, s.v1, s.v2], float), np.array([[0, 1, 2]]))
        elif isinstance(s, Patch):
            v, nn = np.asarray(s.vertices, float), np.asarray(s.normals, float)
            nn = nn / np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), 1e-300)
            f = np.array([[0, j, j + 1] for j in range(1, len(v) - 1)])
            add_triangles(obj, v, f, nn)
        elif isinstance(s, Box):
            lo, hi = np.minimum(s.lo, s.hi), np.maximum(s.lo, s.hi)
            v, f = box_triangles(lo, hi)
            add_triangles(obj, v, f)
        elif isinstance(s, Mesh):
            v = np.asarray(s.vertices, float)
            f = np.asarray(s.faces, np.int64).reshape(-1, 3)
            nn = None
            if s.normals is not None:
                nn = np.asarray(s.normals, float)
                nn = nn / np.maximum(np.linalg.norm(nn, axis=1, keepdims=True), 1e-300)
            uv = None
            if s.uvs is not None and isinstance(getattr(scene.materials[obj.material], "texture", None),
                                                ImageTexture):
                # Mitsuba meshes have one (u, v) per vertex: one vertex per face corner
                corners = f.reshape(-1)
                v, f = v[corners], np.arange(len(corners)).reshape(-1, 3)
                nn = None if nn is None else nn[corners]
                uv = np.asarray(s.uvs, float).reshape(-1, 2)
            add_triangles(obj, v, f, nn, uv)
        else:
            raise ValueError(f"shape {type(s).__name__} has no Mitsuba counterpart here")

    def mesh_parts(triangles: dict) -> list[MeshPart]:
        parts = []
        for (m_id, smooth, textured), items in triangles.items():
            vs, fs, ns, uvs, offset = [], [], [], [], 0
            for v, f, n, uv in items:
                vs.append(v)
                fs.append(f + offset)
                if smooth:
                    ns.append(n)
                if textured:
                    uvs.append(uv)
                offset += len(v)
            parts.append(MeshPart(
                name=safe_id(f"mesh_{m_id}_{'smooth' if smooth else 'flat'}{'_uv' if textured else ''}", taken),
                material=m_id, vertices=np.concatenate(vs), faces=np.concatenate(fs),
                normals=np.concatenate(ns) if smooth else None,
                texcoords=np.concatenate(uvs) if textured else None))
        return parts

    class Target:  # where place() puts what it plans
        def __init__(self):
            self.shapes, self.triangles = [], {}

    mid = None
    target = Target()
    shapegroups, instances, group_ids = {}, [], {}
    # a group is written once, as a Mitsuba shapegroup in its own space, and placed by instances,
    # unless a member needs something per placement (a solid pattern rides on each placed object;
    # an infinite plane is cut off around the scene) or uses a shape Mitsuba cannot instance
    exact_groups = {name for name, members in scene.groups.items()
                    if not any(isinstance(getattr(scene.materials[m.material], "texture", None), Pattern)
                               or isinstance(m.shape, Plane) for m in members)}
    for obj in scene.objects:
        if obj.instance is not None and obj.instance[0] in exact_groups:
            name, number, member = obj.instance
            if name not in group_ids:
                scene_target, target = target, Target()
                for m in scene.groups[name]:
                    place(m)
                group_ids[name] = safe_id("group_" + name, taken)
                shapegroups[group_ids[name]] = (target.shapes, mesh_parts(target.triangles))
                target = scene_target
            if member == 0:
                placement = np.eye(4) if obj.placement is None else np.asarray(obj.placement, float)
                instances.append((group_ids[name], placement.tolist()))
            continue
        place(obj)
    shapes = target.shapes
    meshes = mesh_parts(target.triangles)

    background = np.asarray(scene.settings.background, float)
    notes = approximation_notes(scene, tessellation) + notes
    return Plan(
        sensor=sensor_of(scene, far_clip=max(1e4, 4.0 * extent)),
        integrator=integrator_of(scene, falloff),
        materials=materials, lights=lights, shapes=shapes, meshes=meshes,
        background=background if np.any(background != 0.0) else None, notes=notes,
        shapegroups=shapegroups, instances=instances, material_of=material_name,
    )


def approximation_notes(scene: Scene, tessellation: int = TESSELLATION) -> list[str]:
    """What the Mitsuba side renders only approximately, one line per kind of
    shape (``compare`` and ``export`` print them)."""
    def named(objects):
        names = [o.name for o in objects if o.name]
        shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        return f" ({shown})" if shown else ""

    cones = [o for o in scene.objects if isinstance(o.shape, Cone)]
    cylinders = [o for o in cones if o.shape.base_radius == o.shape.apex_radius]
    planes = [o for o in scene.objects if isinstance(o.shape, Plane)]
    notes = []
    tessellated = [o for o in cones if not (EXACT_CYLINDERS and o in cylinders)]
    if tessellated:
        notes.append(f"{len(tessellated)} cone(s) and cylinder(s){named(tessellated)} as meshes of {tessellation} "
                     f"segments round, with the exact normals at the vertices: the silhouette is a polygon")
    if planes:
        centre, radius = scene_size(scene)
        extent = PLANE_EXTENT * (radius + float(np.linalg.norm(centre)))
        notes.append(f"{len(planes)} infinite plane(s){named(planes)} as squares of half side {extent:.3g} "
                     f"(Mitsuba has no infinite plane: the far horizon is cut off)")
    return notes
