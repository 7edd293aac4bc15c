"""Sampled soft shadows against Mitsuba's spherical area light, statistically
(tile-mean Welch test over seeded renders of both sides)."""

import numpy as np
import pytest

from whitted.grading.welch import Estimate, tile_welch
from whitted.sampling import parse_aa
from whitted.scene.load import load_scene
from whitted.scene.model import (
    Camera, PhysicalMaterial, PointLight, Polygon, RenderSettings, Scene, SceneObject, Sphere,
)
from whitted.trace.render import render

from conftest import REFERENCE_SCENES

W, H, RUNS = 64, 48, 4


def ball_over_floor() -> Scene:
    floor = Polygon(np.array([[-6, 0, 6], [6, 0, 6], [6, 0, -6], [-6, 0, -6]], float))
    objects = [SceneObject(floor, "floor", "floor"), SceneObject(Sphere(np.array([0.0, 0.8, 0.0]), 0.5), "ball", "ball")]
    mats = {"floor": PhysicalMaterial("diffuse", reflectance=np.full(3, 0.7)),
            "ball": PhysicalMaterial("diffuse", reflectance=np.array([0.8, 0.3, 0.2]))}
    light = PointLight(np.array([1.0, 3.0, 1.0]), np.full(3, 12.0), radius=0.6, name="lamp")
    camera = Camera(np.array([0.0, 2.5, 4.5]), np.array([0.0, 0.3, 0.0]), np.array([0.0, 1.0, 0.0]), fov=50.0)
    return Scene(camera, [light], mats, objects, RenderSettings(model="physical"))


def physical_scene_with_a_big_lamp() -> Scene:
    """The physical reference scene, its lamp grown to a sphere.  Its
    directional light is left out: in Mitsuba the lamp is a solid sphere that
    casts a shadow of its own in that light, while our lights are not objects."""
    scene = load_scene(REFERENCE_SCENES / "physical.toml")
    scene.lights = [scene.lights[0]]
    scene.lights[0].radius = 0.7
    return scene


def prepared(scene: Scene) -> Scene:
    s = scene.settings
    s.width, s.height, s.max_depth = W, H, 0
    s.soft_shadows, s.shadow_samples = "sampled", 48
    return scene


def our_runs(scene: Scene, scale: float = 1.0) -> list[np.ndarray]:
    runs = []
    for seed in range(RUNS):
        scene.settings.shadow_seed = seed  # another set of points on the light each run
        runs.append(scale * render(scene, aa=parse_aa("supersample:2:jitter", seed=seed)))
    return runs


@pytest.mark.parametrize("make", [ball_over_floor, physical_scene_with_a_big_lamp])
def test_sampled_spherical_light_matches_mitsubas_area_light(make):
    from whitted.reference.compare import area_light_render

    scene = prepared(make())
    theirs = Estimate.from_runs([area_light_render(scene, spp=32, seed=seed) for seed in range(RUNS)])
    ours = our_runs(scene)
    result = tile_welch(Estimate.from_runs(ours), theirs, tile=8, alpha=0.01)
    assert result is not None and result["rejected_tiles"] <= 1, result
    # the soft shadow is really there: some pixels are partly lit
    mean = np.mean(ours, axis=0)[..., 0]
    assert np.any((mean > 0.02) & (mean < 0.8 * mean.max()))
    # and the test has power: a light 5% too bright is caught
    biased = tile_welch(Estimate.from_runs([1.05 * r for r in ours]), theirs, tile=8, alpha=0.01)
    assert biased["rejected_tiles"] > 1
