"""Point lights with a radius, indirect light on, in a closed room, against Cycles (4 diffuse
bounces). Cycles traces a sphere light's shape; our lights are points (a ball of samples) and
have none, so no path is stopped by one. The reference lets its paths through the lights'
shapes (cycles_reference: transparent_max_bounces); with the limit at 0, every sphere blocked
the others' indirect light and Cycles read 10 % darker than a correct render (a sweep of scenes
the project did not build: 600 lights of 1–8 cm in a closed room)."""
import math
import random

import numpy as np
import pytest

import blender_render as br
import cycles_reference as cr
from blend_scenes.make_light_scenes import diffuse_material
from stats import luminance

CYCLES_SAMPLES = 512
LIGHTS = 400


def sphere_light_room(scene, radius: float):
    """An 8 × 6 × 3 m room of albedo 0.7 (closed: the camera is inside), LIGHTS point lights of
    `radius` 1.6–2.9 m high, 64×48."""
    walls = diffuse_material("walls", (0.7, 0.7, 0.7))
    quads = {"floor": [(-4, -3, 0), (4, -3, 0), (4, 3, 0), (-4, 3, 0)],
             "ceiling": [(-4, -3, 3), (4, -3, 3), (4, 3, 3), (-4, 3, 3)],
             "back": [(-4, 3, 0), (4, 3, 0), (4, 3, 3), (-4, 3, 3)],
             "front": [(-4, -3, 0), (4, -3, 0), (4, -3, 3), (-4, -3, 3)],
             "left": [(-4, -3, 0), (-4, 3, 0), (-4, 3, 3), (-4, -3, 3)],
             "right": [(4, -3, 0), (4, 3, 0), (4, 3, 3), (4, -3, 3)]}
    for name, verts in quads.items():
        br.add_mesh(name, verts, [(0, 1, 2, 3)], material=walls)
    rng = random.Random(1)
    for i in range(LIGHTS):
        br.add_light(f"P{i}", "POINT", (rng.uniform(-3.8, 3.8), rng.uniform(-2.8, 2.8), rng.uniform(1.6, 2.9)),
                     energy=300.0 / LIGHTS, shadow_soft_size=radius)
    br.add_camera((0.0, -2.9, 1.7), (math.radians(80), 0, 0), 64, 48, lens=18)
    scene.render.engine = "MANYLIGHTS"
    scene.cycles.diffuse_bounces = 4
    cr.centres_only(scene)


@pytest.mark.slow
def test01_sphere_lights_light_a_closed_room_as_in_cycles(scene):
    """The room's image mean (direct + 4 bounces) within 3 % of Cycles' with 6 cm lights, and
    Cycles' own mean with 6 cm lights within 3 % of its mean with points (the reference does not
    let the lights' shapes block paths). Measured: ours / Cycles 0.998; Cycles 6 cm / points
    0.995 (0.866 with transparent_max_bounces 0, where ours / Cycles read 1.147)."""
    sphere_light_room(scene, radius=0.06)
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=4)
    for ob in scene.objects:
        if ob.type == "LIGHT":
            ob.data.shadow_soft_size = 0.0
    points = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=4)
    assert np.all(np.isfinite(ours))
    mean_ours, mean_cycles, mean_points = (float(luminance(a).mean()) for a in (ours, cycles, points))
    print(f"ours / Cycles {mean_ours / mean_cycles:.4f}; Cycles 6 cm / points {mean_cycles / mean_points:.4f}")
    assert abs(mean_cycles / mean_points - 1.0) <= 0.03
    assert abs(mean_ours / mean_cycles - 1.0) <= 0.03
