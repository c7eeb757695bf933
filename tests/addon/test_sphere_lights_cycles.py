"""Point lights with a radius against Cycles: Soft Falloff on and off (direct light), and in
closed rooms with indirect light (4 diffuse bounces). Cycles traces a sphere light's shape;
our lights are points (a ball of samples) and have none, so no path is stopped by one. The reference lets its paths through the lights'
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
    br.add_room(4, 3, 3, diffuse_material("walls", (0.7, 0.7, 0.7)))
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
    let the lights' shapes block paths). Measured: ours / Cycles 0.996 (the lights soft,
    Blender's default; 0.998 read as spheres); Cycles 6 cm / points 0.995 (0.866 with
    transparent_max_bounces 0, where ours / Cycles read 1.147)."""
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


@pytest.mark.slow
@pytest.mark.parametrize("soft", [True, False])
def test02_soft_falloff_on_and_off_as_in_cycles(scene, soft):
    """A point light of radius 0.4 m, 0.5 m above a grey floor with a box (direct light):
    Blender's Soft Falloff (its default: Cycles' disc facing the receiver, lights.py) and the
    sphere light without it, each within 1 % of Cycles' image mean and 3 % of its brightest
    tenth of the pixels (right below the light, where the two differ by 60 %). Measured: soft
    on 1.0011 / 1.0043, off 0.9997 / 1.0016 (soft on read as the sphere: 1.2775 / 1.4406)."""
    br.add_plane("Floor", size=6.0, material=diffuse_material("floor", (0.6, 0.6, 0.6)))
    br.add_box("Box", 0.3, 0.3, 0.6, diffuse_material("box", (0.7, 0.4, 0.3)), location=(0.9, 0.4, 0))
    light = br.add_light("Bulb", "POINT", (0.0, 0.0, 0.5), energy=150.0, shadow_soft_size=0.4)
    light.data.use_soft_falloff = soft
    br.add_camera((0, -3.2, 2.6), (math.radians(52), 0, 0), 64, 48)
    scene.render.engine = "MANYLIGHTS"
    scene.manyl.indirect = False
    cr.centres_only(scene)
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=0)
    lo, lc = luminance(ours), luminance(cycles)
    bright = lc >= np.quantile(lc, 0.9)
    mean, top = float(lo.mean() / lc.mean()), float(lo[bright].mean() / lc[bright].mean())
    print(f"soft falloff {soft}: image mean {mean:.4f}, brightest tenth {top:.4f}")
    assert abs(mean - 1) <= 0.01 and abs(top - 1) <= 0.03


@pytest.mark.slow
def test03_soft_falloff_lights_its_first_bounce_as_in_cycles(scene):
    """Indirect light from a soft-falloff light near the floor of a small closed room (4
    bounces): the light paths' first hits get its falloff t²/(t² + r²) too (vpl.py), so the
    room's image mean is within 3 % of Cycles'. Measured: 0.989 (1.073 without the paths' falloff)."""
    br.add_room(1, 1, 2, diffuse_material("walls", (0.7, 0.7, 0.7)))
    br.add_light("Bulb", "POINT", (0.3, 0.5, 0.45), energy=60.0, shadow_soft_size=0.3)
    br.add_camera((0.0, -0.95, 1.3), (math.radians(70), 0, 0), 64, 48, lens=14)
    scene.render.engine = "MANYLIGHTS"
    scene.cycles.diffuse_bounces = 4
    cr.centres_only(scene)
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=4)
    ratio = float(luminance(ours).mean() / luminance(cycles).mean())
    print(f"soft light in a small room: ours / Cycles {ratio:.4f}")
    assert abs(ratio - 1) <= 0.03
