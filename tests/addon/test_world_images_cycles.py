"""Environment images as Cycles reads them (direct light from the world on a floor with an
occluder, pixel centres): an 8-bit sRGB PNG decoded from sRGB after interpolation, and the
Environment Texture's Mirror Ball projection."""
import math

import bpy
import numpy as np
import pytest
from PIL import Image

import blender_render as br
import cycles_reference as cr
from blend_scenes.make_light_scenes import diffuse_material
from stats import luminance

CYCLES_SAMPLES = 256


def sky_with_a_sun_spot(width=64, height=32) -> np.ndarray:
    """An equirectangular sky (rows top first): a blue gradient above the horizon, dim below,
    and a bright spot 45° up."""
    v, u = (np.mgrid[0:height, 0:width] + 0.5) / np.array([height, width])[:, None, None]
    theta = v * np.pi
    sky = (np.stack([0.2 + 0.1 * np.cos(theta), 0.25 + 0.1 * np.cos(theta), 0.35 + 0.1 * np.cos(theta)], -1)
           * (theta < np.pi / 2)[..., None] + 0.05)
    sky[(np.abs(theta - np.pi / 4) < 0.15) & (np.abs(u - 0.3) < 0.03)] = (40.0, 35.0, 25.0)
    return sky


def occluder_under_world(scene, image_path, projection):
    br.add_mesh("Floor", [(-8, -8, 0), (8, -8, 0), (8, 8, 0), (-8, 8, 0)], [(0, 1, 2, 3)],
                material=diffuse_material("floor", (0.6, 0.6, 0.6)))
    br.add_box("Box", 0.5, 0.5, 1.6, diffuse_material("box", (0.7, 0.3, 0.2)))
    br.add_camera((0, -6, 4), (math.radians(56), 0, 0), 64, 48)
    tree = scene.world.node_tree
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(str(image_path))
    if env.image.is_float:   # as an HDR file loads (a generated image saved keeps its sRGB tag)
        env.image.colorspace_settings.name = "Linear Rec.709"
    env.projection = projection
    tree.links.new(env.outputs["Color"], tree.nodes["Background"].inputs["Color"])
    scene.render.engine = "MANYLIGHTS"
    scene.manyl.indirect = False
    cr.centres_only(scene)


def mean_ratio(scene) -> float:
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=0)
    return float(luminance(ours).mean() / luminance(cycles).mean())


@pytest.mark.slow
@pytest.mark.parametrize("interpolation", ["Linear", "Closest"])
def test01_eight_bit_srgb_environment_is_decoded_as_cycles(scene, tmp_path, interpolation):
    """The sky saved as an 8-bit PNG (sRGB): decoded, and for Linear interpolation decoded after
    interpolating (the map upsampled in its encoded values, world.py upsample_encoded). Image
    mean within 1.5 % of Cycles'. Measured: Linear 0.998, Closest 0.997 (read undecoded: 2.7×;
    decoded texel by texel: 1.17×)."""
    path = tmp_path / "sky.png"
    Image.fromarray(np.round(np.clip(sky_with_a_sun_spot() / 10, 0, 1) * 255).astype(np.uint8)).save(path)
    occluder_under_world(scene, path, "EQUIRECTANGULAR")
    scene.world.node_tree.nodes["Environment Texture"].interpolation = interpolation
    ratio = mean_ratio(scene)
    print(f"8-bit sRGB sky, {interpolation}: image mean {ratio:.4f} of Cycles'")
    assert abs(ratio - 1) <= 0.015


@pytest.mark.slow
def test02_mirror_ball_environment_is_resampled_as_cycles(scene, tmp_path):
    """The same float sky as a Mirror Ball image (rendered from the equirectangular one by
    Cycles' mirrorball_to_direction): resampled into the map we sample (world.py
    mirror_ball_to_equirect), image mean within 1.5 % of Cycles'. Measured: 1.0020 (read as
    equirectangular, as before: 0.764, its shadow the wrong way)."""
    sky = sky_with_a_sun_spot()[::-1]            # rows from the bottom, as envmap_lookup reads
    n = 64
    y, x = (np.mgrid[0:n, 0:n] + 0.5) / n * 2 - 1   # ball coordinates: x → u, y → v (rows from the bottom)
    inside = x * x + y * y <= 1
    dy = -np.sqrt(np.maximum(1 - x * x - y * y, 0))
    d = np.stack([x, dy, y], -1)
    i = np.array([0.0, -1.0, 0.0])
    d = 2 * (d @ i)[..., None] * d - i             # Cycles mirrorball_to_direction: the reflection
    u = 0.5 - np.arctan2(d[..., 1], d[..., 0]) / (2 * np.pi)
    v = 0.5 + np.arcsin(np.clip(d[..., 2], -1, 1)) / np.pi
    ball = sky[np.clip((v * sky.shape[0]).astype(int), 0, sky.shape[0] - 1),
               np.clip((u * sky.shape[1]).astype(int), 0, sky.shape[1] - 1)] * inside[..., None]
    image = bpy.data.images.new("ball", n, n, float_buffer=True)
    image.pixels.foreach_set(np.concatenate([ball, np.ones((n, n, 1))], -1).astype(np.float32).ravel())
    image.filepath_raw = str(tmp_path / "ball.exr")
    image.file_format = "OPEN_EXR"
    image.save()
    occluder_under_world(scene, tmp_path / "ball.exr", "MIRROR_BALL")
    ratio = mean_ratio(scene)
    print(f"mirror ball: image mean {ratio:.4f} of Cycles'")
    assert abs(ratio - 1) <= 0.015
