"""The scene model: the one description of a scene that every loader fills in.

Every scene format (the project's TOML, Haines' NFF, Mitsuba XML, OBJ meshes)
loads into these dataclasses; the tracer, the Mitsuba harness and the
walkthroughs read only these.  Vectors are float64 numpy arrays of shape (3,);
colours are RGB triples, linear.

Shading follows ``docs/rendering-contract.md``: a scene chooses the
classic (lecture Phong) or the physical model; each model has its own material
type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Union

import numpy as np

from whitted.scene.rules import Rule, Validated, checked


Vec3 = np.ndarray
RGB = np.ndarray

# The choices of the string settings (the TOML reader takes them from the rules below).
MODELS = ("classic", "physical")
STAGES = ("local", "shadows", "full")  # the lecture's three versions of the tracer
SPHERE_TESTS = ("quadratic", "geometric")
POLYGON_TESTS = ("crossing", "angle_sum")
SOFT_SHADOWS = ("none", "sampled", "fake")
TIR_RULES = ("mirror_ray", "merged")  # what the classic model spawns under total internal reflection
RAY_EPSILONS = ("float32", "float64")  # the precision the spawn offset is scaled for (whitted.trace.optics)

# The rules fields share (whitted.scene.rules: checked on every assignment).
VECTOR = Rule("vector")
NONZERO = Rule("vector", nonzero=True)
COLOUR = Rule("colour")
NOT_NEGATIVE = Rule("number", minimum=0.0)
POSITIVE = Rule("number", positive=True)
NAME = Rule("string")


def _grey(value: float):
    return lambda: np.full(3, value)


# --------------------------------------------------------------------------
# Camera
# --------------------------------------------------------------------------


@dataclass
class Camera(Validated):
    """Perspective pinhole camera (lecture: "positionEye" and the virtual screen).

    ``fov`` is in degrees and spans ``fov_axis`` ("x" = horizontal, "y" =
    vertical).  ``fov_between`` says what the angle is measured between:
    "edges" (the image edges, Mitsuba's and our TOML's convention) or
    "centres" (the centres of the edge pixels, NFF's convention).
    """

    eye: Vec3 = checked(VECTOR)
    look_at: Vec3 = checked(VECTOR)
    up: Vec3 = checked(NONZERO)
    fov: float = checked(Rule("number", between=(0.0, 180.0), unit=" degrees"), 45.0)
    fov_axis: Literal["x", "y"] = checked(Rule("string", choices=("x", "y")), "x")
    fov_between: Literal["edges", "centres"] = checked(Rule("string", choices=("edges", "centres")), "edges")

    def what(self) -> str:
        return "[camera]"

    def basis(self) -> tuple[Vec3, Vec3, Vec3]:
        """(forward, right, true_up), unit and orthogonal; image right = forward x up."""
        forward = self.look_at - self.eye
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right = right / np.linalg.norm(right)
        true_up = np.cross(right, forward)
        return forward, right, true_up

    def pixel_pitch(self, width: int, height: int) -> float:
        """Size of one (square) pixel on the image plane at distance 1."""
        span = 2.0 * np.tan(np.radians(self.fov) / 2.0)
        n = width if self.fov_axis == "x" else height
        if self.fov_between == "centres":
            n = n - 1
        return span / max(n, 1)

    def fov_x_edges(self, width: int, height: int) -> float:
        """Horizontal fov between image edges in degrees (what Mitsuba's sensor takes)."""
        return float(np.degrees(2.0 * np.arctan(self.pixel_pitch(width, height) * width / 2.0)))


# --------------------------------------------------------------------------
# Lights
# --------------------------------------------------------------------------


@dataclass
class PointLight(Validated):
    """A point light.  Classic model: colour ``I_L``, no falloff (unless
    ``falloff`` is set).  Physical model: radiant intensity, 1/r^2 falloff."""

    position: Vec3 = checked(VECTOR)
    intensity: RGB = checked(COLOUR)
    ambient: RGB = checked(COLOUR, default_factory=_grey(0.0))  # per-light ambient A_L (classic)
    falloff: bool = checked(Rule("boolean"), False)  # classic model only: divide by r^2 when asked
    radius: float = checked(NOT_NEGATIVE, 0.0)  # > 0: a spherical light, for soft shadows (whitted.trace.shadows)
    name: str = checked(NAME, "light")

    def what(self) -> str:
        return f"light '{self.name}'"


@dataclass
class DirectionalLight(Validated):
    """A light at infinity.  ``direction`` is the way the light travels (Mitsuba's
    convention); ``intensity`` is the irradiance E (physical) or colour I_L (classic)."""

    direction: Vec3 = checked(NONZERO)
    intensity: RGB = checked(COLOUR)
    ambient: RGB = checked(COLOUR, default_factory=_grey(0.0))
    name: str = checked(NAME, "light")

    def what(self) -> str:
        return f"light '{self.name}'"


@dataclass
class SpotLight(Validated):
    """A spot light (Mitsuba's ``spot``): a point light that shines into a cone
    around ``direction`` (the way the light travels).  Full intensity within
    ``beam_width`` degrees of the axis, none beyond ``cutoff_angle``, and in
    between a linear ramp in the angle (Mitsuba's falloff):
    ``(cutoff - angle) / (cutoff - beam_width)`` (whitted.trace.lights).
    Classic model: ``I_L`` times that factor; physical: radiant intensity
    times it, 1/r^2."""

    position: Vec3 = checked(VECTOR)
    direction: Vec3 = checked(NONZERO)
    intensity: RGB = checked(COLOUR)
    cutoff_angle: float = checked(Rule("number", between=(0.0, 180.0), unit=" degrees"), 20.0)
    beam_width: float = checked(POSITIVE, 15.0)  # degrees, at most cutoff_angle (Mitsuba's default: 3/4 of it)
    ambient: RGB = checked(COLOUR, default_factory=_grey(0.0))
    falloff: bool = checked(Rule("boolean"), False)  # classic model only: divide by r^2 when asked
    radius: float = checked(NOT_NEGATIVE, 0.0)  # > 0: soft shadows, as for a point light
    name: str = checked(NAME, "light")

    def what(self) -> str:
        return f"light '{self.name}'"


Light = Union[PointLight, DirectionalLight, SpotLight]


# --------------------------------------------------------------------------
# Materials and textures
# --------------------------------------------------------------------------


@dataclass
class Checker(Validated):
    """A checker texture.  The squares have side ``size`` and alternate between
    ``color_a`` and ``color_b``.  It is evaluated at the hit point in the two
    world axes other than the dominant axis of the surface normal: square
    (a, b) is ``color_a`` when floor(a/size) + floor(b/size) is even, where
    a, b are the hit point's coordinates along those two axes in increasing
    axis order (x < y < z)."""

    color_a: RGB = checked(COLOUR)
    color_b: RGB = checked(COLOUR)
    size: float = checked(POSITIVE, 1.0)

    def what(self) -> str:
        return "checker texture"


@dataclass
class Pattern:
    """A solid pattern (as in *The Ray Tracer Challenge*), evaluated at the hit
    point in the pattern's own space: world -> the object's space (its
    transform) -> pattern space (``transform``, pattern to object).  With
    (x, y, z) that point:

    * ``stripes``: color_a where floor(x) is even;
    * ``rings``: color_a where floor(sqrt(x^2 + z^2)) is even;
    * ``gradient``: color_a + (color_b - color_a) (x - floor(x));
    * ``checker3d``: color_a where floor(x) + floor(y) + floor(z) is even.
    """

    kind: Literal["stripes", "rings", "gradient", "checker3d"]
    color_a: RGB
    color_b: RGB
    transform: np.ndarray = field(default_factory=lambda: np.eye(4))
    # "object": the pattern rides on its object (pattern space from the object's
    # own space); "world": straight from world space (a Mitsuba file read back)
    space: Literal["object", "world"] = "object"


@dataclass
class ImageTexture:
    """An image (PNG, decoded from sRGB, or EXR: linear) looked up at the hit's
    texture coordinates (u, v) as Mitsuba's ``bitmap`` does: v = 0 is the top
    row, pixel centres at ((i + 0.5) / W, (j + 0.5) / H), bilinear between the
    four nearest, repeating outside [0, 1).  Spheres: longitude/latitude;
    rectangles and disks: Mitsuba's (u, v); planes: planar coordinates
    (``uv_scale`` world units per texture repeat); meshes: their ``vt``."""

    file: str
    pixels: np.ndarray  # (H, W, 3) linear
    uv_scale: float = 1.0  # planes only: the world size of one repeat of the image


Texture = Union[Checker, Pattern, ImageTexture]


@dataclass
class ClassicMaterial(Validated):
    """The lecture's Phong material (contract: "Classic model")."""

    color: RGB = checked(COLOUR)
    ka: float = checked(NOT_NEGATIVE, 0.0)
    kd: float = checked(NOT_NEGATIVE, 1.0)
    ks: float = checked(NOT_NEGATIVE, 0.0)
    shininess: float = checked(NOT_NEGATIVE, 1.0)
    coef_refl: float = checked(NOT_NEGATIVE, 0.0)
    coef_trans: float = checked(NOT_NEGATIVE, 0.0)
    ior: float = checked(NOT_NEGATIVE, 1.0)  # 0: opaque (NFF), traced as 1; scene files want > 0
    texture: Texture | None = None  # replaces ``color`` when set
    name: str = checked(NAME, "material")

    def what(self) -> str:
        return f"material '{self.name}'"


@dataclass
class PhysicalMaterial(Validated):
    """A material of the physical model (contract: "Physical model").

    kind "diffuse": Lambertian BRDF reflectance/pi, both sides;
    kind "mirror": ideal mirror, reflected radiance times specular_reflectance;
    kind "glass": smooth dielectric with exact Fresnel, int_ior inside, ext_ior outside.
    """

    kind: Literal["diffuse", "mirror", "glass"] = checked(Rule("string", choices=("diffuse", "mirror", "glass")))
    reflectance: RGB = checked(COLOUR, default_factory=_grey(0.5))
    specular_reflectance: RGB = checked(COLOUR, default_factory=_grey(1.0))
    int_ior: float = checked(POSITIVE, 1.5)
    ext_ior: float = checked(POSITIVE, 1.0)
    texture: Texture | None = None  # replaces ``reflectance`` when set
    name: str = checked(NAME, "material")

    def what(self) -> str:
        return f"material '{self.name}'"


Material = Union[ClassicMaterial, PhysicalMaterial]


# --------------------------------------------------------------------------
# Shapes (lecture: "Intersection calculations")
# --------------------------------------------------------------------------


@dataclass
class Sphere(Validated):
    center: Vec3 = checked(VECTOR)
    radius: float = checked(POSITIVE)


@dataclass
class Plane(Validated):
    """Infinite plane through ``point`` with unit ``normal``."""

    point: Vec3 = checked(VECTOR)
    normal: Vec3 = checked(NONZERO)


@dataclass
class Polygon(Validated):
    """Planar polygon, convex or concave, vertices (K, 3) in order, K >= 3."""

    vertices: np.ndarray = checked(Rule("points"))


@dataclass
class Triangle(Validated):
    v0: Vec3 = checked(VECTOR)
    v1: Vec3 = checked(VECTOR)
    v2: Vec3 = checked(VECTOR)


@dataclass
class Patch(Validated):
    """Polygon with a normal at each vertex (NFF ``pp``), interpolated across it.
    A patch with more than three vertices is split into a fan of triangles."""

    vertices: np.ndarray = checked(Rule("points"))  # (K, 3)
    normals: np.ndarray = checked(Rule("points"))  # (K, 3)


@dataclass
class Box(Validated):
    """Axis-aligned box between corners ``lo`` and ``hi``."""

    lo: Vec3 = checked(VECTOR)
    hi: Vec3 = checked(VECTOR)


@dataclass
class Cone(Validated):
    """Open cylinder or truncated cone (NFF ``c``), no end caps: the surface
    between a circle of ``base_radius`` around ``base`` and one of
    ``apex_radius`` around ``apex``, both perpendicular to the axis."""

    base: Vec3 = checked(VECTOR)
    base_radius: float = checked(NOT_NEGATIVE)
    apex: Vec3 = checked(VECTOR)
    apex_radius: float = checked(NOT_NEGATIVE)
    closed: bool = checked(Rule("boolean"), False)  # with the two end caps (discs)


@dataclass
class Disk:
    """The unit disk x^2 + y^2 <= 1 in the plane z = 0, normal +z (Mitsuba's
    ``disk``); its object's transform places and sizes it."""


@dataclass
class Rectangle:
    """The unit square [-1, 1]^2 in the plane z = 0, normal +z (Mitsuba's
    ``rectangle``); its object's transform places and sizes it."""


@dataclass
class Mesh:
    """Triangle mesh: vertices (V, 3), faces (F, 3) int; optional vertex normals
    (V, 3) interpolated across each face (flat shading without them)."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    source: str = ""  # file it was loaded from, if any
    uvs: np.ndarray | None = None  # (F, 3, 2): texture coordinates of each face's corners (OBJ vt)


Shape = Union[Sphere, Plane, Polygon, Triangle, Patch, Box, Cone, Disk, Rectangle, Mesh]

# the loaders check shapes with their file and line, compile_shapes turns degenerate
# ones away with the object's place: the rules run on later changes (Validated)
for _shape in (Sphere, Plane, Polygon, Triangle, Patch, Box, Cone):
    _shape._check_init = False


@dataclass
class SceneObject:
    """One object of the scene: a shape with a material (by name)."""

    shape: Shape
    material: str
    name: str = ""
    where: str = ""  # "file:line" it came from, for messages
    # 4x4 object-to-world matrix (None: the shape is given in world space);
    # see whitted.geometry.transform for how a transformed object is intersected
    transform: np.ndarray | None = None
    # (group name, instance number, member number) when the object is one member
    # of a placed group (see Scene.groups); its transform is then the
    # instance's placement times the member's own transform
    instance: tuple[str, int, int] | None = None
    placement: np.ndarray | None = None  # the instance's 4x4 group-to-world matrix


# --------------------------------------------------------------------------
# Render settings and the scene
# --------------------------------------------------------------------------


@dataclass
class RenderSettings(Validated):
    """How the scene is rendered; each field can be overridden on the command line."""

    model: Literal["classic", "physical"] = checked(Rule("string", choices=MODELS), "classic")
    width: int = checked(Rule("integer", minimum=1), 320)
    height: int = checked(Rule("integer", minimum=1), 240)
    # recursive levels below the eye ray (contract: "Recursion")
    max_depth: int = checked(Rule("integer", minimum=0), 5)
    min_weight: float = checked(NOT_NEGATIVE, 0.0)  # accumulated-weight cut-off, off when 0
    background: RGB = checked(COLOUR, default_factory=_grey(0.0))
    ambient: RGB = checked(COLOUR, default_factory=_grey(0.0))  # global ambient A (classic)
    stage: Literal["local", "shadows", "full"] = checked(Rule("string", choices=STAGES), "full")
    sphere_test: Literal["quadratic", "geometric"] = checked(Rule("string", choices=SPHERE_TESTS), "quadratic")
    polygon_test: Literal["crossing", "angle_sum"] = checked(Rule("string", choices=POLYGON_TESTS), "crossing")
    # how the first hit is found: see whitted.accel (auto: none or bvh by size); the name is
    # checked when the scene is traced (whitted.accel.parse_accel)
    accel: str = checked(NAME, "auto")
    # lecture "Soft Shadows" (see whitted.trace.shadows): for lights with a radius,
    # "none" (a hard shadow from the centre), "sampled" (shadow_samples points on
    # the sphere, a feeler to each) or "fake" (hard shadow with a penumbra ramp)
    soft_shadows: Literal["none", "sampled", "fake"] = checked(Rule("string", choices=SOFT_SHADOWS), "none")
    shadow_samples: int = checked(Rule("integer", minimum=1), 16)
    shadow_seed: int = checked(Rule("integer", minimum=0), 0)
    # feelers pass transmitting surfaces, attenuated (not physical)
    transparent_shadows: bool = checked(Rule("boolean"), False)
    # total internal reflection in the classic model (whitted.trace.models.ClassicModel): "mirror_ray",
    # the contract's rule (the transmitted ray goes along the mirror direction, weight coef_trans,
    # beside the reflected ray); "merged", one reflected ray of weight coef_refl + coef_trans (the SPD's
    # rule 9: one ray there, as in Haines' tracer). The physical model traces one ray there under either.
    tir_rule: Literal["mirror_ray", "merged"] = checked(Rule("string", choices=TIR_RULES), "mirror_ray")
    # where secondary rays and feelers start (whitted.trace.optics): (1 + max|q|) * 1500 machine
    # epsilons off the surface, Mitsuba's rule, for "float32" (2^-24: its single-precision variants,
    # the contract's, so that the comparison holds) or "float64" (2^-53: the double precision this
    # tracer computes in; the SPD rules use it, see benchmarks/spd.py)
    ray_epsilon: Literal["float32", "float64"] = checked(Rule("string", choices=RAY_EPSILONS), "float32")

    def what(self) -> str:
        return "[render]"


@dataclass
class Scene:
    camera: Camera
    lights: list[Light]
    materials: dict[str, Material]
    objects: list[SceneObject]
    settings: RenderSettings = field(default_factory=RenderSettings)
    source: str = ""  # the file it was loaded from
    # named groups of objects (in the group's own space) placed by instances;
    # scene.objects holds every placed member too (instance set), so code that
    # only walks objects sees the whole scene, and the tracer intersects each
    # group once in its own space (a two-level structure)
    groups: dict[str, list[SceneObject]] = field(default_factory=dict)

    def material_of(self, obj: SceneObject) -> Material:
        return self.materials[obj.material]

    def check(self) -> None:
        """What a render needs beyond each field's own rule: objects to see, and
        a material for each (an InputError naming the file, or the object)."""
        from whitted.errors import InputError

        where = self.source or None
        if not self.objects:
            raise InputError("the scene has no objects: nothing to render", where)
        wanted = ClassicMaterial if self.settings.model == "classic" else PhysicalMaterial
        for i, obj in enumerate(self.objects):
            if obj.material not in self.materials:
                known = ", ".join(sorted(self.materials)) or "(none defined)"
                raise InputError(f"object {i + 1} ({obj.name or type(obj.shape).__name__.lower()}): no material "
                                 f"named '{obj.material}'; known materials: {known}", where)
        for name, material in self.materials.items():
            if not isinstance(material, wanted):
                raise InputError(f"material '{name}' is not a {self.settings.model}-model material", where)
