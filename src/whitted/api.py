"""The Python API: what a notebook or a script calls (``import whitted as wt``).

Each function is a thin layer over the very code the ``whitted`` command
runs, and the command is a thin layer over these: ``wt.render(scene,
width=320, aa="corners")`` is ``whitted render SCENE --width 320 --aa
corners``.  Scenes are the plain dataclasses of :mod:`whitted.scene.model`;
change them between renders (``scene.materials["red"].color = [0, 1, 0]``),
and every change is checked with the loaders' one-line messages.

Errors in the input are :class:`whitted.errors.InputError` (one line naming
the file and line, or the field); a request that is valid but has no effect
(sampled soft shadows without any light radius) is a :class:`WhittedWarning`.
"""

from __future__ import annotations

import copy
import dataclasses
import time
import warnings
from pathlib import Path

import numpy as np

from whitted.errors import InputError
from whitted.image_io import Image
from whitted.scene.model import Scene

__all__ = [
    "load", "load_dict", "render", "explain", "trace_ray", "local_color", "is_shadowed",
    "compare", "diff", "Image", "RayTree", "RayTrace", "WhittedWarning", "InputError",
]


class WhittedWarning(UserWarning):
    """A valid request that has no effect (the command line prints it as a warning)."""


# --------------------------------------------------------------------------
# Scenes
# --------------------------------------------------------------------------


def load(path) -> Scene:
    """Read a scene file: ``.toml`` (the project's format), ``.nff`` (Haines'
    Neutral File Format) or ``.xml`` (a documented subset of Mitsuba 3's)."""
    from whitted.scene.load import load_scene

    return load_scene(path)


def load_dict(data: dict, source: str = "<dict>") -> Scene:
    """A scene from a dict with the TOML format's tables (``render``,
    ``camera``, ``lights``, ``materials``, ``objects``), checked exactly as a
    ``.toml`` file is, with the same messages.  Mesh files are looked up
    relative to the folder of ``source`` (the current folder by default)."""
    from whitted.scene.load import load_dict as _load_dict

    return _load_dict(data, source)


# The settings a render may override: the command line's options, by keyword.
OVERRIDES = ("width", "height", "max_depth", "min_weight", "stage", "sphere_test", "polygon_test", "accel",
             "soft_shadows", "shadow_samples", "transparent_shadows", "tir_rule",
             "ray_epsilon")


def with_overrides(scene: Scene, option=lambda name: name, seed: int | None = None, **values) -> Scene:
    """A copy of ``scene`` with the given render settings (None: the scene's own).

    ``option`` turns a setting's name into the name the user typed (the
    command line passes ``--max-depth`` style names) for the messages.  A
    width alone keeps the scene's aspect ratio, and so does a height alone."""
    unknown = sorted(set(values) - set(OVERRIDES))
    if unknown:
        raise InputError(f"unknown setting {unknown[0]!r}; the settings are {', '.join(OVERRIDES)}, aa, seed, workers")
    scene = copy.copy(scene)
    s = scene.settings = dataclasses.replace(scene.settings)
    width, height = values.pop("width", None), values.pop("height", None)
    for name, value in (("width", width), ("height", height)):
        if value is not None and (not isinstance(value, (int, np.integer)) or value < 1):
            raise InputError(f"{option(name)} must be a positive number of pixels, got {value}")
    if width is not None and height is None:
        height = max(1, round(width * s.height / s.width))
    elif height is not None and width is None:
        width = max(1, round(height * s.width / s.height))
    if width is not None:
        s.width, s.height = int(width), int(height)
    for name, value in values.items():
        if value is None:
            continue
        try:
            setattr(s, name, value)
        except InputError as error:  # "[render]: 'max_depth' must be ...": name the option instead
            message = error.message.split(": ", 1)[-1].replace(f"'{name}'", option(name))
            raise InputError(message) from None
    if seed is not None:
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"{option('seed')} must be a whole number, 0 or more, got {seed}")
        s.shadow_seed = int(seed)
    check_scene(scene)
    return scene


def check_scene(scene: Scene) -> None:
    """Everything a render needs, checked before it starts: objects, their
    materials, the acceleration structure's name, and settings that would
    have no effect (warned about)."""
    from whitted.accel import parse_accel

    where = scene.source or None
    scene.check()
    if scene.settings.accel != "auto":
        parse_accel(scene.settings.accel)
    s = scene.settings
    if s.soft_shadows != "none" and not any(getattr(light, "radius", 0.0) > 0.0 for light in scene.lights):
        warnings.warn(WhittedWarning(
            f"{where + ': ' if where else ''}soft shadows {s.soft_shadows!r} have no effect: no light has a "
            f"radius (give a point light radius > 0)"), stacklevel=3)


def antialiasing(aa, seed: int = 0):
    """An ``--aa`` text (``"corners"``, ``"supersample:4:jitter"``, ...) or an Antialiasing."""
    from whitted.sampling import Antialiasing, parse_aa

    if aa is None:
        return Antialiasing(seed=seed)
    if isinstance(aa, Antialiasing):
        return aa
    if not isinstance(aa, str):
        raise InputError(f"aa must be a text such as 'corners' or 'supersample:2', got {aa!r}")
    return parse_aa(aa, seed)


# workers=None: every core for a render of at least this many eye rays, one process below: the
# workers' start (about a second on two cores: the worker server imports the tracer and loads the
# kernels, beside the render) costs more than they save on a smaller one, where the one process's
# bundles already share the cores in threads (README, "Speed")
AUTO_WORKERS_RAYS = 1 << 22


def check_workers(workers, option: str = "workers", eye_rays: int | None = None) -> int:
    """The number of worker processes: ``workers`` checked, or for None every core
    (one where ``eye_rays`` is fewer than AUTO_WORKERS_RAYS)."""
    from whitted.trace.render import default_workers

    if workers is None:
        return default_workers() if eye_rays is None or eye_rays >= AUTO_WORKERS_RAYS else 1
    if not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InputError(f"{option} must be 1 or more, got {workers}")
    return int(workers)


# --------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------


class RenderJob:
    """A render checked and ready (the scene with its overrides, the antialiasing,
    the workers): every check is done when this exists, no ray is traced yet."""

    def __init__(self, scene: Scene, aa="none", seed: int | None = None, workers: int | None = 1,
                 stats: bool = False, progress: bool = False, option=lambda name: name, **settings):
        self.aa = antialiasing(aa, 0 if seed is None else seed)
        self.scene = with_overrides(scene, option, seed=seed, **settings)
        s = self.scene.settings
        eye_rays = s.width * s.height * (self.aa.k ** 2 if self.aa.kind == "supersample" else 1)
        self.workers = check_workers(workers, option("workers"), eye_rays)
        self.compare_feelers = stats
        self.progress = progress

    def run(self) -> tuple[Image, object, object]:
        """Trace: the image, the sample pattern and the Stats."""
        from whitted.trace.render import render_samples
        from whitted.stats import Stats

        stats = Stats(compare_feelers=self.compare_feelers)
        start = time.perf_counter()
        pattern, radiance = render_samples(self.scene, self.aa, stats, progress=self.progress, workers=self.workers)
        pixels = pattern.reduce(radiance)
        seconds = time.perf_counter() - start
        s = self.scene.settings
        info = dict(width=s.width, height=s.height, model=s.model, stage=s.stage, max_depth=s.max_depth,
                    aa=str(self.aa), rays_per_pixel=float(pattern.rays_per_pixel), seconds=seconds)
        return Image(pixels, stats.as_dict(), info), pattern, stats


def render(scene: Scene, *, aa: str = "none", seed: int | None = None, workers: int | None = 1,
           stats: bool = False, progress: bool = False, **settings) -> Image:
    """Render ``scene`` into an :class:`~whitted.image_io.Image`.

    Keyword overrides are the command line's options: ``width``, ``height``
    (one alone keeps the aspect ratio), ``max_depth``, ``min_weight``,
    ``stage`` ("local", "shadows", "full"), ``sphere_test``,
    ``polygon_test``, ``accel``, ``soft_shadows``, ``shadow_samples``,
    ``transparent_shadows``, ``tir_rule`` ("mirror_ray", "merged"), ``ray_epsilon``
    ("float32", "float64": the spawn offset's precision); ``aa`` ("none", "supersample:K[:jitter]",
    "corners", "adaptive[:THRESHOLD[:DEPTH]]"), ``seed``, ``workers`` (1 by
    default here; None: every core, for a render of 2^22 eye rays or more, else one), ``stats`` (also count what closest-hit
    feelers would cost).  The scene itself is not changed.  ``img.stats``
    holds the figures ``--stats`` prints; ``img.info`` the settings, rays per
    pixel and seconds."""
    image, _, _ = RenderJob(scene, aa, seed, workers, stats, progress, **settings).run()
    return image


# --------------------------------------------------------------------------
# One pixel, one ray, one point
# --------------------------------------------------------------------------


class RayTree:
    """The ray tree of a pixel (``explain``) or of one ray (``trace_ray``).

    ``str(tree)`` is the text ``whitted explain`` prints; ``tree.color`` the
    final colour; ``tree.nodes`` every call of the tracer (kind, depth,
    weight, origin, direction, hit, lights, colour, children), ``tree.roots``
    the eye rays.  ``tree.plot()`` draws it over a view of the scene."""

    def __init__(self, scene: Scene, explanation, header: str | None = None):
        self.scene = scene
        self.explanation = explanation
        self.header = header

    @property
    def color(self) -> np.ndarray:
        return self.explanation.color

    @property
    def nodes(self) -> list:
        return self.explanation.nodes

    @property
    def roots(self) -> list:
        return [self.explanation.nodes[i] for i in self.explanation.roots]

    def __str__(self) -> str:
        text = self.explanation.text()
        if self.header is not None:
            text = "\n".join([self.header] + text.split("\n")[1:])
        return text

    def __repr__(self) -> str:
        return str(self)

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython: the text, not a repr
        printer.text(str(self))

    def plot(self, path=None, width: int = 480, height: int = 360):
        """Draw the tree over the scene seen from the side (eye ray white, reflected
        blue, transmitted green, feelers yellow, red where blocked).  Writes the PNG
        to ``path`` when given; returns the picture (it shows itself in Jupyter)."""
        import tempfile

        from PIL import Image as PILImage

        from whitted.trace.explain import plot_ray_tree

        if path is not None:
            from whitted.outputs import check_output_file

            check_output_file(path, "plot", (".png",))
            plot_ray_tree(self.scene, self.explanation, path, width, height)
            return PILImage.open(path)
        with tempfile.TemporaryDirectory() as folder:
            target = Path(folder) / "tree.png"
            plot_ray_tree(self.scene, self.explanation, target, width, height)
            with PILImage.open(target) as picture:
                return picture.copy()


def explain(scene: Scene, pixel: tuple[int, int], *, aa: str = "none", seed: int | None = None,
            **settings) -> RayTree:
    """The ray tree of pixel ``(row, col)``, traced by the functions ``render``
    uses; its colour is the rendered pixel, bit for bit.  Overrides as for
    :func:`render`."""
    from whitted.trace.explain import explain_pixel

    row, col = _pixel(pixel)
    scene = with_overrides(scene, seed=seed, **settings)
    return RayTree(scene, explain_pixel(scene, row, col, antialiasing(aa, seed or 0)))


def _pixel(pixel) -> tuple[int, int]:
    try:
        row, col = pixel
        return int(row), int(col)
    except (TypeError, ValueError):
        raise InputError(f"pixel must be (row, col), got {pixel!r}") from None


def _vector(value, name: str) -> np.ndarray:
    from whitted.scene.rules import RuleError, triple

    try:
        return triple(value if isinstance(value, np.ndarray) else list(value), name)
    except (RuleError, TypeError) as error:
        raise InputError(str(error) if isinstance(error, RuleError) else f"{name} must be 3 numbers") from None


def _unit(value, name: str) -> np.ndarray:
    v = _vector(value, name)
    length = float(np.linalg.norm(v))
    if length == 0.0:
        raise InputError(f"{name} must not be the zero vector")
    return v / length


class RayTrace:
    """One ray's colour and what it is made of: ``local`` (ambient plus each
    light's diffuse and specular terms at the first hit), ``reflected`` and
    ``transmitted`` (the coefficient times the secondary ray's colour), so that
    ``color = local + reflected + transmitted``; ``hit`` (object, t, q, normal)
    or None; ``tree`` the whole :class:`RayTree`."""

    def __init__(self, tree: RayTree):
        self.tree = tree
        root = tree.roots[0]
        self.color = np.array(root.color)
        self.hit = root.hit
        self.local = np.zeros(3)
        if root.hit is not None:
            self.local = (np.zeros(3) if root.ambient is None else np.array(root.ambient)) + sum(
                (e["diffuse"] + e["specular"] for e in root.lights), np.zeros(3))
        parts = {"reflected": np.zeros(3), "transmitted": np.zeros(3)}
        for child in (tree.nodes[c] for c in root.children):
            parts[child.kind] = parts[child.kind] + child.coefficient * child.color
        self.reflected, self.transmitted = parts["reflected"], parts["transmitted"]

    def __repr__(self) -> str:
        f = lambda v: "(" + ", ".join(f"{x:.4g}" for x in v) + ")"  # noqa: E731
        what = "background" if self.hit is None else self.hit["object"]
        return (f"<RayTrace {what}: color {f(self.color)} = local {f(self.local)} + reflected "
                f"{f(self.reflected)} + transmitted {f(self.transmitted)}>")


def trace_ray(scene: Scene, origin, direction, depth: int | None = None, **settings) -> RayTrace:
    """Trace one ray with the tracer's own ``ray_tracer`` (a bundle of one),
    to ``depth`` recursive levels (default: the scene's max_depth)."""
    from whitted.trace.explain import Explanation, RayTreeRecorder
    from whitted.trace.tracer import TraceContext, trace_eye_rays

    if depth is not None:
        settings["max_depth"] = depth
    scene = with_overrides(scene, **settings)
    s = scene.settings
    p = _vector(origin, "origin")[None, :]
    d = _unit(direction, "direction")[None, :]
    recorder = RayTreeRecorder(scene, np.asarray(s.background, dtype=np.float64))
    color = trace_eye_rays(TraceContext(scene, recorder=recorder), p, d)[0]
    explanation = Explanation(-1, -1, [0], recorder.roots, recorder.nodes, color, s)
    header = (f"ray from ({', '.join(f'{x:.6g}' for x in p[0])}) along ({', '.join(f'{x:.6g}' for x in d[0])}): "
              f"model {s.model}, stage {s.stage}, max_depth {s.max_depth}, min_weight {s.min_weight:g}")
    return RayTrace(RayTree(scene, explanation, header))


def _one_hit(scene: Scene, ctx, point, normal, view, material: int):
    from whitted.trace.tracer import HitPoints

    q = _vector(point, "point")[None, :]
    n = _unit(normal, "normal")[None, :]
    v = _unit(view, "view")[None, :]
    if float(n[0] @ v[0]) < 0.0:  # the normal faces the viewer, as at a hit
        n = -n
    return HitPoints(rows=np.array([0]), q=q, n=n, n_geom=n.copy(), entering=np.array([True]), d=-v, v=v,
                     t=np.array([1.0]), obj=np.array([0]), mat=np.array([material]), ids=None)


def _with_material(scene: Scene, material) -> tuple[Scene, int]:
    """The scene (a copy with ``material`` added when it is a material object)
    and the material's number."""
    if isinstance(material, str):
        if material not in scene.materials:
            known = ", ".join(sorted(scene.materials)) or "(none defined)"
            raise InputError(f"no material named {material!r}; known materials: {known}")
        return scene, list(scene.materials).index(material)
    scene = copy.copy(scene)
    scene.materials = {**scene.materials, "(given material)": material}
    return scene, len(scene.materials) - 1


def local_color(scene: Scene, point, normal, view, material, shadows: bool = True) -> np.ndarray:
    """The lecture's local component at one point: ambient plus, for each
    light, Phong's diffuse and specular terms (physical model: Lambert), with
    a feeler to each light unless ``shadows`` is False.  ``normal`` is turned
    to face ``view`` (the unit vector toward the viewer, V = -d);
    ``material`` is a material name of the scene or a material object."""
    from whitted.trace.shading import local_color as _local_color
    from whitted.trace.tracer import TraceContext

    scene, index = _with_material(scene, material)
    scene = with_overrides(scene)
    ctx = TraceContext(scene)
    return _local_color(ctx, _one_hit(scene, ctx, point, normal, view, index), use_feelers=shadows)[0]


def _light(scene: Scene, light):
    if isinstance(light, (int, np.integer)) and not isinstance(light, bool):
        if not 0 <= light < len(scene.lights):
            raise InputError(f"light {light} does not exist; the scene has {len(scene.lights)} lights")
        return scene.lights[light]
    if isinstance(light, str):
        for candidate in scene.lights:
            if candidate.name == light:
                return candidate
        raise InputError(f"no light named {light!r}; lights: {', '.join(l.name for l in scene.lights)}")
    return light


def is_shadowed(scene: Scene, point, light, normal=None) -> bool:
    """The shadow feeler: is anything between ``point`` and ``light`` (a light
    of the scene, its number or its name)?  The feeler starts off the surface
    along ``normal`` as in the tracer (default: toward the light).  With soft
    shadows, True when any part of the light is hidden."""
    from whitted.trace.shadows import feeler, light_points, toward_light
    from whitted.trace.tracer import TraceContext

    scene = with_overrides(scene)
    light = _light(scene, light)
    q = _vector(point, "point")[None, :]
    ctx = TraceContext(scene)
    shares = []
    from whitted.sampling.keys import index_keys

    # one point: its feelers' key is its place (0), as for any ray traced without a pattern
    for position, _normal, weight in light_points(light, scene.settings, index_keys(1),
                                                  patches=ctx.model.SAMPLE_PATCHES):
        at = position if position is None or position.ndim == 1 else position[0]
        n = toward_light(light, at, q)[0] if normal is None else _unit(normal, "normal")[None, :]
        share, _ = feeler(ctx, light, at, q, np.asarray(n))
        shares.append(float(share[0]))
    return bool(min(shares) < 1.0)


# --------------------------------------------------------------------------
# The Mitsuba harness and the grader
# --------------------------------------------------------------------------


def compare(scene: Scene, *, native: bool = False, aa: str | None = None, spp: int = 256,
            sampler: str | None = None, jitter: bool = True, tolerance: float = 1e-3, max_share: float = 1e-3,
            seed: int = 0, workers: int = 1, offset: str | None = None, output_dir=None,
            option=lambda name: name, **settings):
    """Render ``scene`` with the tracer and with Mitsuba 3 and compare them
    (``whitted compare``): a Comparison with ``passed``, ``figures`` (the
    numbers ``compare`` prints, a dict), ``report()``, both images (``ours``,
    ``mitsuba``) and the off pixels (``bad``, ``edge``, ``float32``).  Same
    rays by default; ``native=True``: Mitsuba's own sampling, ``spp`` samples
    per pixel (``sampler``: "independent" or "stratified", ``jitter``), and
    the tracer's ``aa`` (default supersample:4:jitter).  ``offset``: where
    Mitsuba's secondary rays start ("shading" or "geometric" normal).  With
    ``output_dir`` the images and figures are written there too."""
    from whitted.reference import compare as harness

    if not tolerance > 0:
        raise InputError(f"{option('tolerance')} must be positive, got {tolerance}")
    if not 0 <= max_share <= 1:
        raise InputError(f"{option('max_share')} must be between 0 and 1, got {max_share}")
    if not isinstance(spp, (int, np.integer)) or spp < 1:
        raise InputError(f"{option('spp')} must be 1 or more, got {spp}")
    if offset not in (None, "shading", "geometric"):
        raise InputError(f"{option('offset')} must be shading or geometric, got {offset!r}")
    if aa is None:
        aa = "supersample:4:jitter" if native and spp > 1 else "none"
    job = RenderJob(scene, aa, seed, workers, option=option, **settings)
    harness.check_supported(job.scene)
    if output_dir is not None:
        from whitted.outputs import check_output_dir

        check_output_dir(output_dir, option("output_dir"))
    if offset:
        from whitted.reference import geometry

        geometry.OFFSET = offset
    from whitted.reference import variant  # the harness: the only home of the Mitsuba import
    from whitted.trace.render import render_samples

    variant.mitsuba()  # choose (and say) the variant before the work
    start = time.perf_counter()
    pattern, radiance = render_samples(job.scene, job.aa, workers=job.workers)
    seconds = time.perf_counter() - start
    if native:
        variance, ours_spp = None, 1
        if pattern.name.startswith("supersample"):
            variance, ours_spp = harness.sample_variance(pattern, radiance)
        result = harness.native(job.scene, pattern.reduce(radiance), ours_variance=variance, ours_spp=ours_spp,
                                spp=spp, sampler=sampler or ("stratified" if spp == 1 else "independent"),
                                jitter=jitter and spp > 1, seed=seed, tolerance=tolerance, max_share=max_share,
                                seconds_ours=seconds)
    else:
        result = harness.same_ray(job.scene, pattern, tolerance=tolerance, max_share=max_share,
                                  ours_radiance=radiance)
        result.figures["seconds"] = {"ours": seconds, **result.figures["seconds"]}
    if output_dir is not None:
        result.paths = harness.write_outputs(result, output_dir, tolerance)
    return result


def diff(test, reference, thresholds=None, output_dir=None):
    """Grade ``test`` against ``reference`` (``whitted diff``): paths, Images or
    linear arrays.  Returns the grader's Result: ``verdict`` (PASS, WARN,
    FAIL), ``reason``, ``metrics`` (the table's figures, a dict).
    ``thresholds``: a threshold TOML file (default: the one next to a
    reference path, else the defaults).  With ``output_dir`` the HTML report
    is written there."""
    import tempfile

    from whitted.grading.compare import compare_files
    from whitted.grading.thresholds import load_thresholds, thresholds_for

    if output_dir is not None:
        from whitted.outputs import check_output_dir

        check_output_dir(output_dir, "output_dir")
    with tempfile.TemporaryDirectory() as folder:
        paths = []
        for role, value in (("test", test), ("reference", reference)):
            if isinstance(value, (str, Path)):
                paths.append(value)
                continue
            # arrays go through the very checks files get (size, channels, NaN), as .npy
            array = np.asarray(value.array if isinstance(value, Image) else value)
            path = Path(folder) / f"{role}.npy"
            np.save(path, array, allow_pickle=False)
            paths.append(path)
        if thresholds is not None:
            t = load_thresholds(thresholds)
        elif isinstance(reference, (str, Path)):
            t = thresholds_for(reference)
        else:
            t = None
        result = compare_files(paths[0], paths[1], t)
        if output_dir is not None:
            from whitted.grading.report import write_report

            write_report(result, output_dir)
    return result
