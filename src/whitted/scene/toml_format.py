'''The project's own scene format: TOML, read with the standard library.

Part of the scene layer: :func:`load_toml` reads a ``.toml`` scene into the
scene model (:mod:`whitted.scene.model`).  The file has the tables
``[render]`` (optional), ``[camera]`` (required), ``[[lights]]``,
``[materials.NAME]`` and ``[[objects]]``; the project docs describe every
key.  A scene uses one shading model (``[render] model = "classic"`` or
``"physical"``), and its materials and lights take that model's keys.

Every mistake is an :class:`~whitted.errors.InputError` with the file and
the line of the offending key (or of its table's header).  ``tomllib``
parses the file but reports no positions, so :class:`TomlLocator` scans the
text once to find the line of each table header and key.
'''

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np

from whitted.errors import InputError, read_input_file
from whitted.scene.model import (
    Box,
    Camera,
    Checker,
    ClassicMaterial,
    Cone,
    DirectionalLight,
    Disk,
    ImageTexture,
    Mesh,
    Patch,
    PhysicalMaterial,
    Plane,
    PointLight,
    Pattern,
    Polygon,
    Rectangle,
    RenderSettings,
    Scene,
    SceneObject,
    Sphere,
    SpotLight,
    Triangle,
)
from whitted.scene import matrices
from whitted.scene.obj import load_obj
from whitted.scene.rules import Rule, RuleError, describe, is_number, rule_of, triple

# --------------------------------------------------------------------------
# Where things are in the text
# --------------------------------------------------------------------------

_BARE_OR_QUOTED = r'(?:[A-Za-z0-9_-]+|"(?:[^"\\]|\\.)*"|\'[^\']*\')'
_DOTTED_KEY = re.compile(rf"\s*({_BARE_OR_QUOTED}(?:\s*\.\s*{_BARE_OR_QUOTED})*)\s*=")
_KEY_PART = re.compile(_BARE_OR_QUOTED)


def _key_parts(dotted: str) -> tuple[str, ...]:
    """'materials."red ball"' -> ('materials', 'red ball')."""
    parts = []
    for match in _KEY_PART.finditer(dotted):
        part = match.group(0)
        if part[0] in "\"'":
            part = part[1:-1]
        parts.append(part)
    return tuple(parts)


class TomlLocator:
    """Line numbers of the table headers and keys of a TOML text.

    Positions are paths as in the parsed data, with the index of an
    array-of-tables element: the ``radius`` key of the third ``[[objects]]``
    is ``("objects", 2, "radius")``.  :meth:`line` falls back to the nearest
    enclosing table (or key) it knows, so an inline table or an unusual
    layout still gives a useful line.
    """

    def __init__(self, text: str):
        self.lines: dict[tuple, int] = {}
        array_counts: dict[tuple, int] = {}  # how many [[name]] headers so far
        table: tuple = ()  # path of the current table
        depth = 0  # brackets/braces open across lines (a multi-line value)
        open_string: str | None = None  # the delimiter of an open multi-line string

        for number, line in enumerate(text.splitlines(), start=1):
            if open_string is None and depth == 0:
                stripped = line.strip()
                header = re.match(r"\[\[(.*?)\]\]|\[(.*?)\]", stripped)
                if header:
                    is_array = header.group(1) is not None
                    names = _key_parts(header.group(1) if is_array else header.group(2))
                    if is_array:
                        array_counts[names] = array_counts.get(names, 0) + 1
                    table = self._path(names, array_counts)
                    self.lines.setdefault(table, number)
                else:
                    key = _DOTTED_KEY.match(line)
                    if key:
                        self.lines.setdefault(table + _key_parts(key.group(1)), number)
            depth, open_string = self._scan(line, depth, open_string)

    @staticmethod
    def _path(names: tuple, array_counts: dict) -> tuple:
        """Insert the current element index after each array-of-tables name."""
        path: tuple = ()
        for i, name in enumerate(names):
            path += (name,)
            if names[: i + 1] in array_counts:
                path += (array_counts[names[: i + 1]] - 1,)
        return path

    @staticmethod
    def _scan(line: str, depth: int, open_string: str | None) -> tuple[int, str | None]:
        """Follow brackets and strings through one line (comments end it)."""
        i = 0
        while i < len(line):
            if open_string is not None:
                if line.startswith(open_string, i):
                    i += len(open_string)
                    open_string = None
                    continue
                if line[i] == "\\" and open_string != "'''":
                    i += 1
                i += 1
                continue
            char = line[i]
            if char == "#":
                break
            if line.startswith('"""', i) or line.startswith("'''", i):
                open_string = line[i : i + 3]
                i += 3
                continue
            if char in "\"'":
                end = i + 1
                while end < len(line) and line[end] != char:
                    end += 2 if (char == '"' and line[end] == "\\") else 1
                i = end + 1
                continue
            if char in "[{":
                depth += 1
            elif char in "]}":
                depth = max(depth - 1, 0)
            i += 1
        return depth, open_string

    def line(self, path: tuple) -> int | None:
        """Line of ``path``, or of the nearest enclosing table or key found."""
        for n in range(len(path), 0, -1):
            if path[:n] in self.lines:
                return self.lines[path[:n]]
        return None


# --------------------------------------------------------------------------
# Checking values
# --------------------------------------------------------------------------

_REQUIRED = object()  # marks a key without a default


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


_describe = describe
_is_number = is_number


class _Table:
    """One table of the scene file, with the checks that turn its values into
    model values.  The checks and their messages are the scene model's rules
    (:mod:`whitted.scene.rules`); every failed check raises an InputError
    that names the table (``what``) and points at the key's line."""

    def __init__(self, data: dict, path: tuple, what: str, file: str, locator: TomlLocator):
        self.data = data
        self.path = path
        self.what = what
        self.file = file
        self.locator = locator

    def error(self, message: str, key: str | None = None) -> InputError:
        line = self.locator.line(self.path + ((key,) if key else ()))
        return InputError(f"{self.what}: {message}", self.file, line)

    def check_keys(self, allowed, other_model: dict | None = None, model: str = "") -> None:
        """Reject keys outside ``allowed``.  ``other_model`` maps keys that
        belong to the other shading model to its name, for a clearer message."""
        for key in self.data:
            if key in allowed:
                continue
            if other_model and key in other_model:
                raise self.error(
                    f"'{key}' belongs to the {other_model[key]} model, "
                    f'but this scene uses model = "{model}"',
                    key,
                )
            raise self.error(
                f"unknown key '{key}'; allowed keys: {', '.join(sorted(allowed))}", key
            )

    def has(self, key: str) -> bool:
        return key in self.data

    def get(self, key: str, default):
        if key not in self.data:
            if default is _REQUIRED:
                raise self.error(f"missing required key '{key}'")
            return default
        return self.data[key]

    def checked(self, key: str, rule: Rule, default=_REQUIRED):
        """The value of ``key`` checked and converted by ``rule`` (a default is taken as is)."""
        if key not in self.data:
            if default is _REQUIRED:
                raise self.error(f"missing required key '{key}'")
            return default
        try:
            return rule.check(self.data[key], key)
        except RuleError as error:
            raise self.error(str(error), key) from None

    def number(self, key, default=_REQUIRED, minimum=None, positive=False) -> float:
        default = default if default is _REQUIRED else float(default)
        return self.checked(key, Rule("number", minimum=minimum, positive=positive), default)

    def integer(self, key, default=_REQUIRED, minimum=None) -> int:
        default = default if default is _REQUIRED else int(default)
        return self.checked(key, Rule("integer", minimum=minimum), default)

    def string(self, key, default=_REQUIRED, choices=None) -> str:
        return self.checked(key, Rule("string", choices=choices), default)

    def boolean(self, key, default=_REQUIRED) -> bool:
        return self.checked(key, Rule("boolean"), default)

    def vector(self, key, default=_REQUIRED, nonzero=False) -> np.ndarray:
        """Three numbers ``[x, y, z]``."""
        default = default if default is _REQUIRED else np.array(default, dtype=np.float64)
        return self.checked(key, Rule("vector", nonzero=nonzero), default)

    def colour(self, key, default=_REQUIRED) -> np.ndarray:
        """A colour ``[r, g, b]`` or one number for grey; not negative."""
        default = default if default is _REQUIRED or default is None else np.array(default, dtype=np.float64)
        return self.checked(key, Rule("colour"), default)

    def _triple(self, value, key, name, what="3 numbers [x, y, z]") -> np.ndarray:
        try:
            return triple(value, name, what)
        except RuleError as error:
            raise self.error(str(error), key) from None

    def points(self, key, minimum: int = 3, exactly: int | None = None) -> np.ndarray:
        """A list of ``[x, y, z]`` points, as an array of shape (K, 3)."""
        value = self.get(key, _REQUIRED)
        if not isinstance(value, list):
            raise self.error(
                f"'{key}' must be a list of [x, y, z] points, got {_describe(value)}", key
            )
        if exactly is not None and len(value) != exactly:
            raise self.error(f"'{key}' must have exactly {exactly} points, got {len(value)}", key)
        if len(value) < minimum:
            raise self.error(f"'{key}' must have at least {minimum} points, got {len(value)}", key)
        rows = [
            self._triple(point, key, f"point {i + 1} of '{key}'") for i, point in enumerate(value)
        ]
        return np.array(rows)

    def table(self, key: str, what: str) -> "_Table":
        value = self.data[key]
        if not isinstance(value, dict):
            raise self.error(f"'{key}' must be a table, got {_describe(value)}", key)
        return _Table(value, self.path + (key,), what, self.file, self.locator)


# --------------------------------------------------------------------------
# The sections of a scene file
# --------------------------------------------------------------------------

TOP_LEVEL = ("render", "camera", "lights", "materials", "objects", "groups")

RENDER_KEYS = (
    "model", "width", "height", "max_depth", "min_weight", "background",
    "ambient", "stage", "sphere_test", "polygon_test",
    "soft_shadows", "shadow_samples", "transparent_shadows", "tir_rule", "ray_epsilon",
)
CAMERA_KEYS = ("eye", "look_at", "up", "fov", "fov_axis")

CLASSIC_ONLY_LIGHT_KEYS = ("ambient", "falloff")
POINT_LIGHT_KEYS = ("type", "position", "intensity", "name", "ambient", "falloff", "radius")
DIRECTIONAL_LIGHT_KEYS = ("type", "direction", "intensity", "name", "ambient")
SPOT_LIGHT_KEYS = ("type", "position", "direction", "look_at", "intensity", "name", "ambient", "falloff",
                   "radius", "cutoff_angle", "beam_width")

CLASSIC_MATERIAL_KEYS = (
    "color", "ka", "kd", "ks", "shininess", "coef_refl", "coef_trans", "ior", "texture",
)
PHYSICAL_MATERIAL_KEYS = {  # by kind; "type" and "texture" are shared by all kinds below
    "diffuse": ("type", "reflectance", "texture"),
    "mirror": ("type", "specular_reflectance"),
    "glass": ("type", "int_ior", "ext_ior"),
}
ALL_PHYSICAL_MATERIAL_KEYS = (
    "type", "reflectance", "texture", "specular_reflectance", "int_ior", "ext_ior",
)
CHECKER_KEYS = ("type", "color_a", "color_b", "size")
PATTERN_KEYS = ("type", "color_a", "color_b", "transform")
PATTERNS = ("stripes", "rings", "gradient", "checker3d")
IMAGE_TEXTURE_KEYS = ("type", "file", "uv_scale")

OBJECT_KEYS = {  # besides type, material and name
    "sphere": ("center", "radius"),
    "plane": ("point", "normal"),
    "polygon": ("vertices",),
    "triangle": ("vertices",),
    "patch": ("vertices", "normals"),
    "box": ("min", "max"),
    "cone": ("base", "base_radius", "apex", "apex_radius", "closed"),
    "cylinder": ("base", "apex", "radius", "closed"),
    "disk": ("center", "normal", "radius"),
    "rectangle": ("center", "normal", "half_size"),
    "mesh": ("file", "translate", "scale"),
    "instance": ("group",),
}
COMMON_OBJECT_KEYS = ("type", "material", "name", "transform")
TRANSFORM_STEPS = ("translate", "scale", "rotate", "matrix", "look_at")


class _SceneReader:
    def __init__(self, data: dict, file: str, locator: TomlLocator):
        self.data = data
        self.file = file
        self.locator = locator
        self.root = _Table(data, (), "scene", file, locator)
        self.model = "classic"

    def read(self) -> Scene:
        self.root.check_keys(TOP_LEVEL)
        settings = self.render()
        camera = self.camera()
        materials = self.materials()
        lights = [self.light(table, i) for i, table in enumerate(self.array("lights", "light"))]
        groups = self.groups(materials)
        objects = []
        placed: dict[str, int] = {}
        for i, table in enumerate(self.array("objects", "object")):
            obj = self.object(table, i, materials, groups)
            if isinstance(obj, SceneObject):
                objects.append(obj)
                continue
            name, placement, where, label = obj  # an instance: its group's members, placed
            number = placed.get(name, 0)
            placed[name] = number + 1
            for k, member in enumerate(groups[name]):
                own = np.eye(4) if member.transform is None else member.transform
                objects.append(SceneObject(
                    shape=member.shape, material=member.material, name=f"{label}/{member.name}",
                    where=member.where or where, transform=placement @ own,
                    instance=(name, number, k), placement=placement,
                ))
        return Scene(
            camera=camera,
            lights=lights,
            materials=materials,
            objects=objects,
            settings=settings,
            source=self.file,
            groups=groups,
        )

    # -- [groups.NAME] ------------------------------------------------------------

    def groups(self, materials: dict) -> dict:
        """Named groups: ``[groups.NAME]`` with an optional ``transform`` and its
        ``[[groups.NAME.objects]]``, in the group's own space.  A member may be
        an instance of another group (a nested group, as in The Ray Tracer
        Challenge): it is expanded into that group's members, placed, so each
        group is a flat list of shapes (as a Mitsuba shapegroup must be); a
        group that contains itself, directly or not, is an error at the line
        of the instance."""
        if "groups" not in self.data:
            return {}
        all_groups = self.root.table("groups", "[groups]")
        names = dict.fromkeys(all_groups.data)  # what an instance may name
        result: dict = {}

        def resolve(name: str, chain: tuple) -> None:
            if name in result:
                return
            t = all_groups.table(name, f"group '{name}'")
            t.check_keys(("transform", "objects"))
            own = self.transform(t)
            members = t.data.get("objects", [])
            if not isinstance(members, list) or not members or not all(isinstance(m, dict) for m in members):
                raise t.error(f"a group needs one or more [[groups.{name}.objects]] tables", "objects")
            flat = []
            for i, data in enumerate(members):
                m = _Table(data, t.path + ("objects", i), f"object {i + 1} of group '{name}'", self.file,
                           self.locator)
                inner = data.get("group") if data.get("type") == "instance" else None
                if isinstance(inner, str):
                    if inner in chain + (name,):
                        path = " -> ".join(chain + (name, inner))
                        raise m.error(f"group '{inner}' would contain itself ({path})", "group")
                    if inner in all_groups.data:
                        resolve(inner, chain + (name,))
                obj = self.object(m, i, materials, names, what=m.what, siblings=members)
                if isinstance(obj, SceneObject):
                    flat.append(obj)
                    continue
                placed, placement, where, label = obj  # a nested instance: that group's members, placed here
                for member in result[placed]:
                    below = np.eye(4) if member.transform is None else member.transform
                    flat.append(SceneObject(shape=member.shape, material=member.material,
                                            name=f"{label}/{member.name}", where=member.where or where,
                                            transform=placement @ below))
            for obj in flat:
                if own is not None:
                    obj.transform = own @ (np.eye(4) if obj.transform is None else obj.transform)
            result[name] = flat

        for name in all_groups.data:
            resolve(name, ())
        return result

    # -- transform = [...] ----------------------------------------------------------

    def transform(self, t: _Table) -> np.ndarray | None:
        """The ``transform`` list of steps, composed in the order written, or
        None without one.  A step is a one-key table: ``{translate = [x, y,
        z]}``, ``{scale = s}`` or ``{scale = [sx, sy, sz]}``, ``{rotate =
        {axis = [x, y, z], angle = degrees}}``, ``{matrix = [[...] x 4]}`` (rows)
        or ``{look_at = {origin, target, up}}``.  A matrix without an inverse
        is an error at the line of the key."""
        if not t.has("transform"):
            return None
        steps = t.data["transform"]
        if isinstance(steps, dict):
            steps = [steps]
        if not isinstance(steps, list) or not all(isinstance(step, dict) for step in steps):
            raise t.error("'transform' must be a list of steps such as [{translate = [0, 1, 0]}, "
                          "{scale = 2}]", "transform")
        matrices_ = []
        for i, step in enumerate(steps):
            if len(step) != 1 or next(iter(step)) not in TRANSFORM_STEPS:
                raise t.error(f"step {i + 1} of 'transform' must be one of {{{', '.join(TRANSFORM_STEPS)} = ...}}, "
                              f"got {_describe(step)}", "transform")
            kind, value = next(iter(step.items()))
            s_ = _Table({kind: value}, t.path + ("transform",), f"{t.what}: step {i + 1} of 'transform'",
                        self.file, self.locator)
            matrices_.append(self.transform_step(s_, kind, value))
        m = matrices.compose(matrices_)
        if matrices.singular(m):
            raise t.error("'transform' is degenerate (a zero scale or a singular matrix): "
                          "it has no inverse", "transform")
        return m

    def transform_step(self, s_: _Table, kind: str, value) -> np.ndarray:
        if kind == "translate":
            return matrices.translation(s_.vector("translate"))
        if kind == "scale":
            if _is_number(value):
                return matrices.scaling(s_.number("scale"))
            return matrices.scaling(s_.vector("scale"))
        if kind == "rotate":
            r = s_.table("rotate", s_.what)
            r.check_keys(("axis", "angle"))
            return matrices.rotation(r.vector("axis", nonzero=True), r.number("angle"))
        if kind == "matrix":
            rows = value
            if _is_number(rows[0] if isinstance(rows, list) and rows else None) and len(rows) == 16:
                rows = [rows[4 * i: 4 * i + 4] for i in range(4)]
            if (not isinstance(rows, list) or len(rows) != 4
                    or not all(isinstance(r, list) and len(r) == 4 and all(_is_number(v) for v in r) for r in rows)):
                raise s_.error(f"'matrix' must be 4 rows of 4 numbers (or 16 numbers), got {_describe(value)}",
                               "matrix")
            m = np.array(rows, dtype=np.float64)
            if not np.all(np.isfinite(m)):
                raise s_.error("'matrix' must be finite", "matrix")
            if not np.array_equal(m[3], [0.0, 0.0, 0.0, 1.0]):
                raise s_.error(f"the last row of 'matrix' must be [0, 0, 0, 1] (an affine map), got {m[3].tolist()}",
                               "matrix")
            return m
        la = s_.table("look_at", s_.what)
        la.check_keys(("origin", "target", "up"))
        try:
            return matrices.look_at(la.vector("origin"), la.vector("target"), la.vector("up", [0.0, 1.0, 0.0]))
        except ValueError as error:
            raise la.error(str(error)) from None

    def array(self, key: str, what: str) -> list[_Table]:
        """The elements of an array of tables such as ``[[lights]]``."""
        value = self.data.get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.root.error(f"'{key}' must be written as [[{key}]] tables", key)
        return [
            _Table(v, (key, i), f"{what} {i + 1}", self.file, self.locator)
            for i, v in enumerate(value)
        ]

    # -- [render] and [camera] -------------------------------------------------

    def render(self) -> RenderSettings:
        defaults = RenderSettings()
        if "render" not in self.data:
            return defaults
        t = self.root.table("render", "[render]")
        t.check_keys(RENDER_KEYS)
        self.model = t.checked("model", rule_of(RenderSettings, "model"), defaults.model)
        if self.model == "physical" and t.has("ambient"):
            raise t.error(
                "'ambient' belongs to the classic model, but this scene uses model = \"physical\"",
                "ambient",
            )
        # each key is checked by the rule its RenderSettings field declares
        values = {key: t.checked(key, rule_of(RenderSettings, key), getattr(defaults, key)) for key in RENDER_KEYS}
        return RenderSettings(**values)

    def camera(self) -> Camera:
        if "camera" not in self.data:
            raise InputError("missing the required [camera] table", self.file, None)
        t = self.root.table("camera", "[camera]")
        t.check_keys(CAMERA_KEYS)
        eye = t.vector("eye")
        look_at = t.vector("look_at")
        up = t.vector("up", [0.0, 1.0, 0.0], nonzero=True)
        fov = t.number("fov", 45.0)
        if not 0.0 < fov < 180.0:
            raise t.error(f"'fov' must be between 0 and 180 degrees, got {fov:g}", "fov")
        forward = look_at - eye
        if not np.any(forward):
            raise t.error("'eye' and 'look_at' are the same point", "look_at")
        sine = np.linalg.norm(np.cross(forward, up)) / (np.linalg.norm(forward) * np.linalg.norm(up))
        if sine <= 1e-12:
            raise t.error("'up' is parallel to the viewing direction", "up")
        return Camera(
            eye=eye,
            look_at=look_at,
            up=up,
            fov=fov,
            fov_axis=t.string("fov_axis", "x", choices=("x", "y")),
            fov_between="edges",
        )

    # -- [[lights]] ---------------------------------------------------------------

    def light(self, t: _Table, index: int):
        kind = t.string("type", choices=("point", "directional", "spot"))
        t.what = f"light {index + 1} ({kind})"
        allowed = {"point": POINT_LIGHT_KEYS, "directional": DIRECTIONAL_LIGHT_KEYS, "spot": SPOT_LIGHT_KEYS}[kind]
        if self.model == "physical":
            allowed = tuple(k for k in allowed if k not in CLASSIC_ONLY_LIGHT_KEYS)
            t.check_keys(allowed, {k: "classic" for k in CLASSIC_ONLY_LIGHT_KEYS}, self.model)
        else:
            t.check_keys(allowed)
        name = t.string("name", f"light {index + 1}")
        intensity = t.colour("intensity", [1.0, 1.0, 1.0])
        ambient = t.colour("ambient", [0.0, 0.0, 0.0])
        if kind == "point":
            return PointLight(
                position=t.vector("position"),
                intensity=intensity,
                ambient=ambient,
                falloff=t.boolean("falloff", False),
                radius=t.number("radius", 0.0, minimum=0.0),
                name=name,
            )
        if kind == "spot":
            return self.spot_light(t, name, intensity, ambient)
        direction = t.vector("direction", nonzero=True)
        return DirectionalLight(
            direction=direction / np.linalg.norm(direction),
            intensity=intensity,
            ambient=ambient,
            name=name,
        )

    def spot_light(self, t: _Table, name: str, intensity, ambient) -> SpotLight:
        position = t.vector("position")
        if t.has("direction") == t.has("look_at"):
            raise t.error("a spot light needs exactly one of 'direction' and 'look_at'", "direction")
        if t.has("direction"):
            direction = t.vector("direction", nonzero=True)
        else:
            direction = t.vector("look_at") - position
            if not np.any(direction):
                raise t.error("'look_at' is the light's own position", "look_at")
        cutoff = t.number("cutoff_angle", 20.0, positive=True)
        if cutoff >= 180.0:
            raise t.error(f"'cutoff_angle' must be below 180 degrees, got {cutoff:g}", "cutoff_angle")
        beam = t.number("beam_width", 0.75 * cutoff, positive=True)
        if beam > cutoff:
            raise t.error(f"'beam_width' ({beam:g}) must not exceed 'cutoff_angle' ({cutoff:g})", "beam_width")
        return SpotLight(
            position=position, direction=direction / np.linalg.norm(direction), intensity=intensity,
            cutoff_angle=cutoff, beam_width=beam, ambient=ambient, falloff=t.boolean("falloff", False),
            radius=t.number("radius", 0.0, minimum=0.0), name=name,
        )

    # -- [materials.NAME] -------------------------------------------------------

    def materials(self) -> dict:
        if "materials" not in self.data:
            return {}
        all_materials = self.root.table("materials", "[materials]")
        result = {}
        for name in all_materials.data:
            t = all_materials.table(name, f"material '{name}'")
            if self.model == "classic":
                result[name] = self.classic_material(t, name)
            else:
                result[name] = self.physical_material(t, name)
        return result

    def classic_material(self, t: _Table, name: str) -> ClassicMaterial:
        physical_only = {
            k: "physical" for k in ALL_PHYSICAL_MATERIAL_KEYS if k not in CLASSIC_MATERIAL_KEYS
        }
        t.check_keys(CLASSIC_MATERIAL_KEYS, physical_only, self.model)
        texture = self.texture(t) if t.has("texture") else None
        if texture is None and not t.has("color"):
            raise t.error("missing required key 'color' (or a 'texture')")
        return ClassicMaterial(
            color=t.colour("color", getattr(texture, "color_a", [0.5, 0.5, 0.5]) if texture else None),
            ka=t.number("ka", 0.0, minimum=0.0),
            kd=t.number("kd", 1.0, minimum=0.0),
            ks=t.number("ks", 0.0, minimum=0.0),
            shininess=t.number("shininess", 1.0, minimum=0.0),
            coef_refl=t.number("coef_refl", 0.0, minimum=0.0),
            coef_trans=t.number("coef_trans", 0.0, minimum=0.0),
            ior=t.number("ior", 1.0, positive=True),
            texture=texture,
            name=name,
        )

    def physical_material(self, t: _Table, name: str) -> PhysicalMaterial:
        classic_only = {
            k: "classic" for k in CLASSIC_MATERIAL_KEYS if k not in ALL_PHYSICAL_MATERIAL_KEYS
        }
        t.check_keys(ALL_PHYSICAL_MATERIAL_KEYS, classic_only, self.model)
        kind = t.string("type", choices=tuple(PHYSICAL_MATERIAL_KEYS))
        t.what = f"material '{name}' ({kind})"
        for key in t.data:
            if key not in PHYSICAL_MATERIAL_KEYS[kind]:
                kinds = [k for k, keys in PHYSICAL_MATERIAL_KEYS.items() if key in keys]
                raise t.error(f"'{key}' applies to {' and '.join(kinds)} materials only", key)
        defaults = PhysicalMaterial(kind=kind)
        return PhysicalMaterial(
            kind=kind,
            reflectance=t.colour("reflectance", defaults.reflectance),
            specular_reflectance=t.colour("specular_reflectance", defaults.specular_reflectance),
            int_ior=t.number("int_ior", defaults.int_ior, positive=True),
            ext_ior=t.number("ext_ior", defaults.ext_ior, positive=True),
            texture=self.texture(t) if t.has("texture") else None,
            name=name,
        )

    def texture(self, material: _Table):
        """A material's ``texture``: the world checker, a solid pattern with its
        own transform, or an image (PNG or EXR, relative to the scene file)."""
        t = material.table("texture", f"texture of {material.what}")
        kind = t.string("type", choices=("checker",) + PATTERNS + ("image",))
        if kind == "checker":
            return self.checker(t)
        if kind == "image":
            t.check_keys(IMAGE_TEXTURE_KEYS)
            relative = t.string("file")
            path = Path(self.file).parent / relative
            from whitted.image_io import read_image  # colour-science decodes sRGB; loaded only when needed

            try:
                pixels = read_image(path)
            except InputError as error:
                raise t.error(f"cannot read the image {relative}: {error.message}", "file") from None
            return ImageTexture(file=str(path), pixels=pixels, uv_scale=t.number("uv_scale", 1.0, positive=True))
        t.check_keys(PATTERN_KEYS)
        own = self.transform(t)
        return Pattern(kind=kind, color_a=t.colour("color_a"), color_b=t.colour("color_b"),
                       transform=np.eye(4) if own is None else own)

    def checker(self, t: _Table) -> Checker:
        t.check_keys(CHECKER_KEYS)
        return Checker(
            color_a=t.colour("color_a"),
            color_b=t.colour("color_b"),
            size=t.number("size", 1.0, positive=True),
        )

    # -- [[objects]] ------------------------------------------------------------

    def object(self, t: _Table, index: int, materials: dict, groups: dict, what: str | None = None,
               siblings: list | None = None):
        """A SceneObject, or for ``type = "instance"`` the tuple (group name,
        placement matrix, where, name) that read() expands into its members."""
        kinds = tuple(OBJECT_KEYS) if groups or what is None else tuple(k for k in OBJECT_KEYS if k != "instance")
        kind = t.string("type", choices=kinds)
        t.what = f"{what or 'object ' + str(index + 1)} ({kind})"
        t.check_keys(COMMON_OBJECT_KEYS + OBJECT_KEYS[kind])
        siblings = self.data["objects"] if siblings is None else siblings
        count = sum(1 for o in siblings[: index + 1] if o.get("type") == kind)
        name = t.string("name", f"{kind} {count}")
        line = self.locator.line(t.path)
        where = f"{self.file}:{line}" if line else self.file
        own = self.transform(t)
        if kind == "instance":
            if t.has("material"):
                raise t.error("an instance takes its members' materials; 'material' is not allowed", "material")
            group = t.string("group")
            if group not in groups:
                known = ", ".join(sorted(groups)) or "(none defined)"
                raise t.error(f"no group named '{group}'; known groups: {known}", "group")
            return group, np.eye(4) if own is None else own, where, name
        material = t.string("material")
        if material not in materials:
            known = ", ".join(sorted(materials)) or "(none defined)"
            raise t.error(f"no material named '{material}'; known materials: {known}", "material")
        shape, placement = self.shape(t, kind)
        if placement is not None:
            own = placement if own is None else own @ placement
        return SceneObject(shape=shape, material=material, name=name, where=where, transform=own)

    def shape(self, t: _Table, kind: str):
        """(shape, placement): the placement is the matrix that puts a unit
        disk or rectangle where its keys say (None for the other shapes)."""
        if kind == "disk":
            centre = t.vector("center", [0.0, 0.0, 0.0])
            normal = t.vector("normal", [0.0, 0.0, 1.0], nonzero=True)
            radius = t.number("radius", 1.0, positive=True)
            return Disk(), matrices.compose([matrices.scaling(radius), matrices.frame_z(normal),
                                             matrices.translation(centre)])
        if kind == "rectangle":
            centre = t.vector("center", [0.0, 0.0, 0.0])
            normal = t.vector("normal", [0.0, 0.0, 1.0], nonzero=True)
            half = t.get("half_size", [1.0, 1.0])
            if not (isinstance(half, list) and len(half) == 2 and all(_is_number(v) and v > 0 for v in half)):
                raise t.error(f"'half_size' must be two positive numbers [hx, hy], got {_describe(half)}",
                              "half_size")
            return Rectangle(), matrices.compose([matrices.scaling([half[0], half[1], 1.0]),
                                                  matrices.frame_z(normal), matrices.translation(centre)])
        return self.plain_shape(t, kind), None

    def plain_shape(self, t: _Table, kind: str):
        if kind == "sphere":
            return Sphere(center=t.vector("center"), radius=t.number("radius", positive=True))
        if kind == "plane":
            normal = t.vector("normal", nonzero=True)
            return Plane(point=t.vector("point"), normal=normal / np.linalg.norm(normal))
        if kind == "polygon":
            return Polygon(vertices=t.points("vertices"))
        if kind == "triangle":
            v = t.points("vertices", exactly=3)
            return Triangle(v[0], v[1], v[2])
        if kind == "patch":
            vertices = t.points("vertices")
            normals = t.points("normals", minimum=0)  # the count is checked just below
            if len(normals) != len(vertices):
                raise t.error(
                    f"'normals' must have one normal per vertex: {_plural(len(vertices), 'vertex')}"
                    f" but {_plural(len(normals), 'normal')}",
                    "normals",
                )
            if not np.all(np.any(normals, axis=1)):
                raise t.error("'normals' must not contain the zero vector", "normals")
            return Patch(vertices=vertices, normals=normals)
        if kind == "box":
            lo, hi = t.vector("min"), t.vector("max")
            if np.any(lo >= hi):
                raise t.error(
                    f"'min' must be below 'max' on every axis, got {lo.tolist()} and {hi.tolist()}",
                    "max",
                )
            return Box(lo=lo, hi=hi)
        if kind in ("cone", "cylinder"):
            base, apex = t.vector("base"), t.vector("apex")
            if kind == "cone":
                base_radius = t.number("base_radius", minimum=0.0)
                apex_radius = t.number("apex_radius", minimum=0.0)
                if base_radius == 0.0 and apex_radius == 0.0:
                    raise t.error("'base_radius' and 'apex_radius' are both zero", "base_radius")
            else:  # a cylinder is a cone with equal radii
                base_radius = apex_radius = t.number("radius", positive=True)
            if np.array_equal(base, apex):
                raise t.error("'base' and 'apex' are the same point", "apex")
            return Cone(base=base, base_radius=base_radius, apex=apex, apex_radius=apex_radius,
                        closed=t.boolean("closed", False))
        return self.mesh(t)

    def mesh(self, t: _Table) -> Mesh:
        relative = t.string("file")
        path = Path(self.file).parent / relative
        if not path.is_file():
            raise t.error(f"mesh file not found: {relative} (looked for {path})", "file")
        mesh = load_obj(path)
        if t.has("scale") and _is_number(t.data["scale"]):
            scale = np.full(3, t.number("scale", positive=True))
        else:
            scale = t.vector("scale", [1.0, 1.0, 1.0])
            if np.any(scale <= 0.0):
                raise t.error(f"'scale' must be positive, got {scale.tolist()}", "scale")
        translate = t.vector("translate", [0.0, 0.0, 0.0])
        # Scale, then translate.  Normals take the inverse scale (then renormalise).
        mesh.vertices = mesh.vertices * scale + translate
        if mesh.normals is not None:
            normals = mesh.normals / scale
            mesh.normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
        return mesh


# --------------------------------------------------------------------------
# Entry point
# --------------------------------------------------------------------------


def load_toml(path) -> Scene:
    """Read a TOML scene file into a :class:`~whitted.scene.model.Scene`.

    Defaults come from :class:`~whitted.scene.model.RenderSettings` and the
    model's dataclasses; the camera's fov defaults to 45 degrees across the
    image width (``fov_axis = "x"``), measured between the image edges.
    Objects without a ``name`` are named by type and count ("sphere 2");
    lights without one "light 1", ...; materials by their table name.
    Each object's ``where`` is "file:line" of its ``[[objects]]`` header.
    """
    file = str(path)
    text = read_input_file(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise _syntax_error(error, file, text) from None
    return _SceneReader(data, file, TomlLocator(text)).read()


def read_dict(data: dict, source: str = "<dict>") -> Scene:
    """A scene from a dict with the file's tables, checked exactly as a file
    (messages name ``source`` instead of a file and line)."""
    if not isinstance(data, dict):
        raise InputError(f"a scene is a dict of tables (camera, objects, ...), got {type(data).__name__}", source)
    return _SceneReader(data, source, TomlLocator("")).read()


def _syntax_error(error: tomllib.TOMLDecodeError, file: str, text: str) -> InputError:
    """tomllib's message "... (at line 3, column 7)" as an InputError at line 3."""
    message = str(error)
    match = re.search(r"\s*\(at line (\d+), column \d+\)$", message)
    if match:
        line = int(match.group(1))
        return InputError(f"TOML syntax error: {message[: match.start()]}", file, line)
    match = re.search(r"\s*\(at end of document\)$", message)
    if match:
        last_line = max(len(text.splitlines()), 1)
        return InputError(
            f"TOML syntax error at the end of the file: {message[: match.start()]}", file, last_line
        )
    return InputError(f"TOML syntax error: {message}", file, None)
