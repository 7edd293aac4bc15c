"""The codes the compiled walk uses (no numba needed to read them)."""

import numpy as np

NO_HIT = np.iinfo(np.int64).max  # the gid of "nothing hit yet": loses every comparison
# kinds of primitive the walk knows, as codes in ``kind[gid]``
SPHERE_QUADRATIC, SPHERE_GEOMETRIC, TRIANGLE, PLANE, POLYGON_CROSSING, POLYGON_ANGLE_SUM, BOX, CONE = range(8)
KINDS = 8
NODES_VISITED, BOX_TESTS = KINDS, KINDS + 1  # counter columns after the per-kind test counts
INSTANCE_TESTS = KINDS + 2  # the two-level walk's column: rays taken into an instance's space
RAYS_PER_TASK = 64  # rays walked one after the other by one thread of the walk (one stack allocation)
PARALLEL_RAYS = 4096  # a smaller bundle is walked by one thread: waking the others would cost more than it saves

# the arrays the walk reads, in this order in its ``data`` tuple: (kind, group attribute, empty shape, dtype)
DATA = (
    ("sphere", "centers", (0, 3), np.float64), ("sphere", "radii", (0,), np.float64),
    ("triangle", "v0", (0, 3), np.float64), ("triangle", "v1", (0, 3), np.float64),
    ("triangle", "v2", (0, 3), np.float64),
    ("plane", "plane_normals", (0, 3), np.float64), ("plane", "offsets", (0,), np.float64),
    ("polygon", "plane_normals", (0, 3), np.float64), ("polygon", "offsets", (0,), np.float64),
    ("polygon", "axes", (0, 2), np.int64), ("polygon", "vertices_2d", (0, 3, 2), np.float64),
    ("polygon", "counts", (0,), np.int64), ("polygon", "band_start", (0,), np.int64),
    ("polygon", "band_v", (0, 3), np.float64), ("polygon", "band_table", (0,), np.int64),
    ("box", "lo", (0, 3), np.float64), ("box", "hi", (0, 3), np.float64),
    ("cone", "bases", (0, 3), np.float64), ("cone", "axes", (0, 3), np.float64),
    ("cone", "heights", (0,), np.float64), ("cone", "base_radii", (0,), np.float64),
    ("cone", "slopes", (0,), np.float64),
)
# each array's place in ``data``, for walk.hit_one (constants, so numba picks the tuple's items at compile time)
_AT = {(kind, name): i for i, (kind, name, _, _) in enumerate(DATA)}
SPHERE_CENTERS, SPHERE_RADII = _AT["sphere", "centers"], _AT["sphere", "radii"]
TRIANGLE_V0, TRIANGLE_V1, TRIANGLE_V2 = _AT["triangle", "v0"], _AT["triangle", "v1"], _AT["triangle", "v2"]
PLANE_NORMALS, PLANE_OFFSETS = _AT["plane", "plane_normals"], _AT["plane", "offsets"]
POLYGON_NORMALS, POLYGON_OFFSETS = _AT["polygon", "plane_normals"], _AT["polygon", "offsets"]
POLYGON_AXES, POLYGON_VERTICES, POLYGON_COUNTS = (_AT["polygon", "axes"], _AT["polygon", "vertices_2d"],
                                                  _AT["polygon", "counts"])
POLYGON_BAND_START, POLYGON_BAND_V, POLYGON_BAND_TABLE = (_AT["polygon", "band_start"], _AT["polygon", "band_v"],
                                                          _AT["polygon", "band_table"])
BOX_LO, BOX_HI = _AT["box", "lo"], _AT["box", "hi"]
CONE_BASES, CONE_AXES, CONE_HEIGHTS, CONE_BASE_RADII, CONE_SLOPES = (
    _AT["cone", "bases"], _AT["cone", "axes"], _AT["cone", "heights"], _AT["cone", "base_radii"], _AT["cone", "slopes"])
