"""The fixed-function pipeline, end to end (lecture: "OpenGL Pipeline
(First Gen)"): vertices -> modelview and projection -> clipping ->
perspective division and viewport -> rasterization into fragments ->
texturing and shading -> per-fragment operations (scissor, alpha, stencil,
depth, blending) -> framebuffer.

:func:`draw` is one draw call of a triangle mesh under a
:class:`~whitted.raster.state.PipelineState`; :func:`rasterize` renders a
whole scene the way the lecture's "local non-recursive" ray caster does:
camera from the scene, background as the clear colour, depth test on,
per-fragment Phong shading.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np

from whitted.raster.clip import VIEW_VOLUME, clip_triangles
from whitted.raster.fragment_ops import FragmentCounts, process_fragments
from whitted.raster.framebuffer import Framebuffer
from whitted.raster.rasterizer import DEFAULT_BUDGET, rasterize_triangles, signed_area2
from whitted.raster.state import DepthState, PipelineState
from whitted.raster.tessellate import DEFAULT_RESOLUTION, TriangleMesh, scene_scale, tessellate_scene
from whitted.raster.transform import camera_matrices, to_clip, to_eye, viewport_transform
from whitted.scene.model import Scene

NEAR_RATIO = 1e-9  # near plane = this times the far plane (the depth buffer is float64)


@dataclass
class MeshFragments:
    """Fragments after the even-odd rule, in the mesh's own terms: the mesh
    triangle, its barycentrics, whether the triangle faced the viewer."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    tri: np.ndarray
    bary: np.ndarray
    front: np.ndarray

    def __len__(self) -> int:
        return len(self.x)


@dataclass
class DrawStats:
    """What a draw call did, and where its time went (seconds per stage:
    "geometry" = transforms, clipping, culling; "rasterize"; "shade" = the
    shader; "fragment ops" = the per-fragment operations without shading)."""

    triangles: int = 0
    clipped: int = 0  # triangles after clipping
    culled: int = 0
    fragments: int = 0
    counts: FragmentCounts = field(default_factory=FragmentCounts)
    seconds: dict = field(default_factory=lambda: {"geometry": 0.0, "rasterize": 0.0, "shade": 0.0,
                                                   "fragment ops": 0.0})


def generate_fragments(mesh: TriangleMesh, state: PipelineState, width: int, height: int,
                       planes=VIEW_VOLUME, budget: int = DEFAULT_BUDGET,
                       stats: DrawStats | None = None) -> MeshFragments:
    """Geometry and rasterization of a draw call: the fragments, in
    submission order, that reach the per-fragment operations."""
    stats = stats if stats is not None else DrawStats()
    start = time.perf_counter()
    stats.triangles += len(mesh)
    viewport = state.viewport or (0, 0, width, height)
    clip = to_clip(mesh.positions, state.modelview, state.projection)
    clipped = clip_triangles(clip, planes)
    stats.clipped += len(clipped)
    window, inv_w = viewport_transform(clipped.clip, viewport, state.depth_range)
    # front or back: the winding in window coordinates (glFrontFace), relative
    # to the winding of the triangle seen from its facing side
    ccw = (signed_area2(window) > 0.0) == (mesh.winding[clipped.parent] > 0.0)
    front = ccw if state.front_face == "ccw" else ~ccw
    keep = {"none": np.ones(len(front), bool), "back": front, "front": ~front,
            "front_and_back": np.zeros(len(front), bool)}[state.cull_face]
    stats.culled += int((~keep).sum())
    kept = np.flatnonzero(keep)
    vx, vy, vw, vh = viewport
    x0, y0 = max(vx, 0), max(vy, 0)
    region = (x0, y0, max(0, min(vx + vw, width) - x0), max(0, min(vy + vh, height) - y0))
    middle = time.perf_counter()
    stats.seconds["geometry"] += middle - start
    frags = rasterize_triangles(window[kept], inv_w[kept], region, budget)
    t = kept[frags.tri]  # clipped triangle
    tri = clipped.parent[t]
    src = clipped.source_bary[t]  # (n, 3, 3): corner k's barycentrics in the mesh triangle
    bary = np.einsum("nk,nkj->nj", frags.bary, src)
    out = MeshFragments(frags.x, frags.y, frags.z, tri, bary, front[t])
    out = even_odd(out, mesh, width, height)
    stats.fragments += len(out)
    stats.seconds["rasterize"] += time.perf_counter() - middle
    return out


def even_odd(frags: MeshFragments, mesh: TriangleMesh, width: int, height: int) -> MeshFragments:
    """The even-odd rule for polygons drawn as fans: of the fragments a
    primitive puts on one pixel, keep the first if there is an odd number
    of them, none if even (the crossing test, as the ray caster's)."""
    eo = np.flatnonzero(mesh.even_odd[frags.tri])
    if len(eo) == 0:
        return frags
    pixel = frags.y[eo].astype(np.int64) * width + frags.x[eo]
    key = mesh.prim[frags.tri[eo]].astype(np.int64) * (width * height) + pixel
    _, first, count = np.unique(key, return_index=True, return_counts=True)
    keep = np.ones(len(frags), dtype=bool)
    keep[eo] = False
    keep[eo[first[count % 2 == 1]]] = True
    idx = np.flatnonzero(keep)
    return MeshFragments(frags.x[idx], frags.y[idx], frags.z[idx], frags.tri[idx], frags.bary[idx], frags.front[idx])


def draw(fb: Framebuffer, mesh: TriangleMesh, state: PipelineState, shader, planes=VIEW_VOLUME,
         budget: int = DEFAULT_BUDGET) -> DrawStats:
    """One draw call: every triangle of ``mesh`` through the pipeline into
    ``fb``.  ``shader`` gives fragment colours and alpha
    (:class:`~whitted.raster.shading.PhongShader`,
    :class:`~whitted.raster.shading.ConstantShader`)."""
    stats = DrawStats()
    frags = generate_fragments(mesh, state, fb.width, fb.height, planes, budget, stats)
    start = time.perf_counter()
    shading = 0.0

    def shade(idx):
        nonlocal shading
        begin = time.perf_counter()
        rgba = shader.rgba(mesh, frags.tri[idx], frags.bary[idx], frags.front[idx])
        shading += time.perf_counter() - begin
        return rgba

    alpha = shader.alpha(mesh, frags.tri, frags.bary, frags.front) if state.alpha.enabled else None
    stats.counts = process_fragments(fb, frags.x, frags.y, frags.z, state, alpha=alpha, shade=shade)
    stats.seconds["shade"] += shading
    stats.seconds["fragment ops"] += time.perf_counter() - start - shading
    return stats


# ---------------------------------------------------------------------------
# A scene, rendered as the local ray caster would
# ---------------------------------------------------------------------------


@dataclass
class RasterScene:
    """A scene made ready for the pipeline: its tessellation, the camera's
    matrices, the base state (depth test on, LESS) and the Phong shader."""

    scene: Scene
    mesh: TriangleMesh
    state: PipelineState
    shader: object
    width: int
    height: int
    near: float
    far: float
    stats: DrawStats | None = None  # of the last draw by rasterize()

    def framebuffer(self, stencil_bits: int = 8) -> Framebuffer:
        """A framebuffer cleared as for the scene: background colour (alpha
        0), depth 1, stencil 0."""
        return Framebuffer(self.width, self.height, stencil_bits,
                           clear_color=np.concatenate([self.scene.settings.background, [0.0]]))

    def objects(self, *names_or_indices) -> TriangleMesh:
        """The part of the mesh that belongs to the named (or numbered) objects."""
        wanted = set()
        for key in names_or_indices:
            if isinstance(key, str):
                matches = [i for i, o in enumerate(self.scene.objects) if o.name == key]
                if not matches:
                    raise KeyError(f"no object named {key!r}")
                wanted.update(matches)
            else:
                wanted.add(int(key))
        return self.mesh.take(np.flatnonzero(np.isin(self.mesh.obj, sorted(wanted))))

    def with_state(self, **changes) -> PipelineState:
        """A copy of the base state with some parts replaced
        (``scissor=ScissorState(True, (0, 0, 40, 30))``, ...)."""
        state = copy.deepcopy(self.state)
        for k, v in changes.items():
            if not hasattr(state, k):
                raise TypeError(f"PipelineState has no {k!r}")
            setattr(state, k, v)
        state.__post_init__()
        return state


def near_far(mesh: TriangleMesh, modelview: np.ndarray, plane_objects=(), plane_distances=(),
             cos_corner: float = 1.0) -> tuple[float, float]:
    """Near and far planes around the mesh: far just beyond its farthest
    vertex, near as far out as clips nothing in view.

    A triangle is nowhere nearer (along the view axis) than its nearest
    corner, so half that depth clips nothing.  The large squares standing
    for infinite planes reach behind the eye; what the frustum sees of a
    plane at distance h from the eye is at least h cos(corner angle) in
    front of it (the corner angle: between the view axis and the frustum's
    edge), so half of that clips nothing either.  If the eye is on a plane or
    geometry reaches behind it, near is ``NEAR_RATIO`` times far (the float64
    depth buffer has precision to spare)."""
    if len(mesh) == 0:
        return NEAR_RATIO, 1.0
    depth = -to_eye(mesh.positions.reshape(-1, 3), modelview)[:, 2].reshape(-1, 3)
    if depth.max() <= 0.0:  # everything behind the eye: nothing to see
        return NEAR_RATIO, 1.0
    far = float(depth.max()) * 1.01
    bounded = ~np.isin(mesh.obj, np.asarray(plane_objects, dtype=np.int64))
    candidates = [float(depth[bounded].min())] if bounded.any() else []
    candidates += [float(h) * cos_corner for h in plane_distances]
    nearest = min(candidates) if candidates else 0.0
    near = 0.5 * nearest if nearest > 0.0 else far * NEAR_RATIO
    return min(max(near, far * NEAR_RATIO), 0.5 * far), far


def prepare(scene: Scene, tessellation: int = DEFAULT_RESOLUTION, width: int | None = None,
            height: int | None = None, near: float | None = None, far: float | None = None,
            plane_extent: float | None = None, opacity: dict[str, float] | None = None) -> RasterScene:
    """Tessellate the scene and set up the camera's matrices and the base
    state: depth test (LESS) on, everything else off, no culling."""
    from whitted.geometry.build import compile_shapes
    from whitted.geometry.plane import PlaneGroup

    s = scene.settings
    width, height = int(width or s.width), int(height or s.height)
    groups = compile_shapes(scene.objects, sphere_test=s.sphere_test, polygon_test=s.polygon_test)
    if plane_extent is None:
        plane_extent = 1e4 * scene_scale(scene, groups)
    mesh = tessellate_scene(scene, tessellation, plane_extent, groups)
    from whitted.raster.shading import PhongShader

    shader = PhongShader(scene, opacity)
    mesh.material = shader.ctx.material_of_object[mesh.obj]
    modelview, _ = camera_matrices(scene.camera, width, height, 1.0, 2.0)
    planes = [g for g in groups if isinstance(g, PlaneGroup)]
    plane_objects = np.concatenate([g.object_index for g in planes]) if planes else []
    eye = np.asarray(scene.camera.eye, dtype=np.float64)
    heights = np.concatenate([np.abs(g.plane_normals @ eye + g.offsets) for g in planes]) if planes else []
    half_diagonal = 0.5 * scene.camera.pixel_pitch(width, height) * np.hypot(width, height)
    auto_near, auto_far = near_far(mesh, modelview, plane_objects, heights, float(np.cos(np.arctan(half_diagonal))))
    near = auto_near if near is None else near
    far = auto_far if far is None else far
    modelview, projection = camera_matrices(scene.camera, width, height, near, far)
    state = PipelineState(modelview=modelview, projection=projection, viewport=(0, 0, width, height),
                          depth=DepthState(enabled=True, func="less", write=True))
    return RasterScene(scene, mesh, state, shader, width, height, near, far)


def rasterize(scene: Scene, tessellation: int = DEFAULT_RESOLUTION, *, width: int | None = None,
              height: int | None = None, near: float | None = None, far: float | None = None,
              plane_extent: float | None = None, opacity: dict[str, float] | None = None,
              framebuffer: bool = False, **state_changes):
    """Render ``scene`` with the pipeline: an image (H, W, 3), linear, row 0
    at the top, like :func:`whitted.trace.render.render` with ``stage =
    "local"``.  ``tessellation`` is the slices of spheres and cones.

    Keyword arguments named like :class:`~whitted.raster.state.PipelineState`
    fields replace parts of the base state (``scissor=ScissorState(True,
    (10, 10, 50, 40))``, ``stencil=...``, ``cull_face="back"``).  With
    ``framebuffer=True`` the result is ``(image, framebuffer, raster_scene)``."""
    rs = prepare(scene, tessellation, width, height, near, far, plane_extent, opacity)
    state = rs.with_state(**state_changes) if state_changes else rs.state
    fb = rs.framebuffer(state.stencil.bits)
    rs.stats = draw(fb, rs.mesh, state, rs.shader)
    image = fb.image()
    return (image, fb, rs) if framebuffer else image


def stage_tile(scene: Scene, tessellation: int = DEFAULT_RESOLUTION) -> tuple[np.ndarray, str, str]:
    """The rasterized image as a tile of ``whitted stages``: (image, label, caption)."""
    start = time.perf_counter()
    image, _, rs = rasterize(scene, tessellation, framebuffer=True)
    seconds = time.perf_counter() - start
    return image, "rasterized (OpenGL pipeline)", f"{len(rs.mesh)} triangles, {seconds:.2f} s"
