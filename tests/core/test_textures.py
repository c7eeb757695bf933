"""Texture programs (manyl_core/textures.py): each operation against values worked out by hand
from Cycles' definitions (src/kernel/svm/*.h), and a textured scene rendered by the core whose
pixels follow the texture exactly (a checker on a diffuse plane under a sun)."""
import math

import numpy as np
import pytest

import manyl_core as mc
from manyl_core import textures as tx
from manyl_core.gather import gather_points
from manyl_core.tracer import Tracer


def image(values, srgb=False):
    """An H×W×4 image from H×W greys (row 0 at the bottom)."""
    v = np.asarray(values, np.float32)
    return tx.TextureImage("test", np.stack([v, v, v, np.ones_like(v)], -1), srgb=srgb)


def at(img, uv, interpolation="Linear", extension="REPEAT"):
    return tx.sample_image(img, np.atleast_2d(np.asarray(uv, np.float64)), interpolation, extension)[:, 0]


def test01_closest_and_linear_interpolation():
    img = image([[0.0, 1.0], [2.0, 3.0]])   # row 0 (bottom): 0, 1; row 1: 2, 3
    assert at(img, (0.1, 0.1), "Closest") == pytest.approx([0.0])
    assert at(img, (0.9, 0.9), "Closest") == pytest.approx([3.0])
    # Pixel centres sit at (i + ½)/size: the image's centre mixes all four equally.
    assert at(img, (0.5, 0.5)) == pytest.approx([1.5])
    # A quarter pixel right of pixel (0, 0)'s centre: ¾·0 + ¼·1.
    assert at(img, (0.375, 0.25)) == pytest.approx([0.25])


def test02_extensions():
    img = image([[0.0, 1.0], [2.0, 3.0]])
    # Repeat wraps: u = 1.1 is u = 0.1. Extend clamps to the edge. Clip is black outside.
    assert at(img, (1.1, 0.1), "Closest", "REPEAT") == pytest.approx([0.0])
    assert at(img, (1.6, 0.1), "Closest", "EXTEND") == pytest.approx([1.0])
    assert at(img, (1.6, 0.1), "Closest", "CLIP") == pytest.approx([0.0])
    assert at(img, (-0.4, 0.1), "Closest", "MIRROR") == pytest.approx([0.0])
    # Linear with Clip at the left border: half of pixel 0 and half of the black outside.
    assert at(img, (0.0, 0.25), "Linear", "CLIP") == pytest.approx([0.0])
    assert at(img, (1.0, 0.25), "Linear", "CLIP") == pytest.approx([0.5])
    assert at(img, (1.0, 0.25), "Linear", "REPEAT") == pytest.approx([0.5])
    assert at(img, (1.0, 0.25), "Linear", "EXTEND") == pytest.approx([1.0])


def test03_cubic_is_the_uniform_b_spline():
    """At a pixel centre the B-spline weights are (1/6, 2/3, 1/6): an impulse reads (2/3)²,
    its neighbour (2/3)(1/6); a constant image stays constant (partition of unity)."""
    impulse = np.zeros((5, 5))
    impulse[2, 2] = 1.0
    img = image(impulse)
    assert at(img, (2.5 / 5, 2.5 / 5), "Cubic") == pytest.approx([4 / 9])
    assert at(img, (3.5 / 5, 2.5 / 5), "Cubic") == pytest.approx([1 / 9])
    uv = np.array([[0.31, 0.77], [0.9, 0.05]])
    assert np.array_equal(tx.sample_image(img, uv, "Smart"), tx.sample_image(img, uv, "Cubic"))  # Cycles' CPU kernel
    flat = image(np.full((4, 4), 0.7))
    assert at(flat, [(0.13, 0.71), (0.5, 0.02)], "Cubic") == pytest.approx([0.7, 0.7])


def test04_srgb_images_decode_after_interpolation():
    """8-bit sRGB images are interpolated encoded and decoded after (Cycles svm_image_texture)."""
    img = tx.TextureImage("s", np.full((1, 2, 4), [[0, 0, 0, 255], [255, 255, 255, 255]], np.uint8), srgb=True)
    mid = tx.sample_image(img, np.array([[0.5, 0.5]]))[0]
    assert mid[:3] == pytest.approx([((0.5 + 0.055) / 1.055) ** 2.4] * 3)
    assert mid[3] == pytest.approx(1.0)
    assert tx.srgb_to_linear(np.array([0.02, 1.0])) == pytest.approx([0.02 / 12.92, 1.0])


def test05_mapping():
    v = np.array([[1.0, 0.0, 0.0]])
    loc, rot, scale = np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, math.pi / 2]]), np.array([[2.0, 1.0, 1.0]])
    # POINT: T·R·S·v = R·(2, 0, 0) + (0, 0, 2) = (0, 2, 2)
    assert tx.mapping("POINT", v, loc, rot, scale)[0] == pytest.approx([0.0, 2.0, 2.0])
    # TEXTURE is POINT's inverse
    back = tx.mapping("TEXTURE", np.array([[0.0, 2.0, 2.0]]), loc, rot, scale)
    assert back[0] == pytest.approx([1.0, 0.0, 0.0])
    # VECTOR ignores the location; NORMAL divides by the scale and normalises
    assert tx.mapping("VECTOR", v, loc, rot, scale)[0] == pytest.approx([0.0, 2.0, 0.0])
    assert tx.mapping("NORMAL", v, loc, rot, scale)[0] == pytest.approx([0.0, 1.0, 0.0])


def test06_checker():
    """svm_checker: ((xi%2 == yi%2) == zi%2) with xi = |floor(x·scale)|: the cell at the
    origin is colour 2, its neighbours along x, y or z colour 1."""
    co = np.array([[0.1, 0.1, 0.1], [1.1, 0.1, 0.1], [0.1, 0.1, 1.1], [-0.4, 0.1, 0.1]])
    c1, c2 = np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0]])
    color, fac = tx.checker(co, np.repeat(c1, 4, 0), np.repeat(c2, 4, 0), np.ones((4, 1)))
    # x = −0.4: |floor(x)| = 1, odd, as at x = 1.1 (the pattern is mirrored, not shifted, at 0)
    assert fac[:, 0] == pytest.approx([0, 1, 1, 1])
    assert color[1] == pytest.approx([1, 0, 0]) and color[0] == pytest.approx([0, 0, 1])


def test07_mix_invert_ramp_math():
    a, b = np.array([[0.2, 0.4, 0.8]]), np.array([[0.5, 1.0, 0.0]])
    half = np.array([[0.5]])
    assert tx.mix_color("MIX", half, a, b)[0] == pytest.approx([0.35, 0.7, 0.4])
    assert tx.mix_color("MULTIPLY", half, a, b)[0] == pytest.approx([0.15, 0.4, 0.4])
    assert tx.mix_color("ADD", half, a, b, clamp_result=True)[0] == pytest.approx([0.45, 0.9, 0.8])
    assert tx.mix_color("SCREEN", np.ones((1, 1)), a, b)[0] == pytest.approx([0.6, 1.0, 0.8])
    assert tx.mix_color("MIX", np.array([[2.0]]), a, b)[0] == pytest.approx(b[0])  # factor clamped
    assert tx.invert(np.array([[0.25]]), a)[0] == pytest.approx(0.75 * a[0] + 0.25 * (1 - a[0]))
    table = np.stack([np.linspace(0, 1, 256)] * 4, -1).astype(np.float32)
    assert tx.ramp_lookup(table, np.array([[0.3]]), True)[0, 0] == pytest.approx(0.3, abs=1e-6)
    assert tx.ramp_lookup(table, np.array([[0.3]]), False)[0, 0] == pytest.approx(76 / 255, abs=1e-6)
    x, y, z = np.array([[-2.0]]), np.array([[0.0]]), np.array([[0.5]])
    assert tx.math_node("DIVIDE", x, y, z, False)[0, 0] == 0.0          # safe division
    assert tx.math_node("POWER", x, z, z, False)[0, 0] == 0.0           # safe_powf
    assert tx.math_node("POWER", x, np.array([[2.0]]), z, False)[0, 0] == pytest.approx(4.0)
    assert tx.math_node("MULTIPLY_ADD", x, z, z, True)[0, 0] == 0.0     # −0.5 clamped
    assert tx.math_node("MODULO", np.array([[-3.5]]), np.array([[2.0]]), z, False)[0, 0] == pytest.approx(-1.5)


class Quad:
    """A 2×2 quad in z = 0 seen from above by an orthographic camera, with UVs = (x, y)/2 + ½
    and tangents along +x: what ShadingPoints needs."""

    def __init__(self, programs, images=(), width=8):
        v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float64)
        tris = np.array([[0, 1, 2], [0, 2, 3]])
        uv = (v[tris][..., :2] + 1) / 2
        tangent = np.zeros((2, 3, 4), np.float32)
        tangent[..., 0], tangent[..., 3] = 1.0, 1.0
        textures = tx.SceneTextures(programs=programs, images=list(images), corner_uv={"": uv},
                                    corner_tangent={"": tangent}, corner_local=v[tris].astype(np.float32),
                                    object_texspace=np.array([[0, 0, 0, 1, 1, 1]], np.float64))
        cam = mc.Camera(matrix_world=np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 5], [0, 0, 0, 1]], np.float64),
                        type="ORTHO", ortho_scale=2.0, width=width, height=width)
        sun = mc.Light(name="Sun", type="SUN", matrix_world=np.eye(4), power=2.0)
        mat = mc.Material(name="m", base_color=(0.5, 0.5, 0.5), roughness=1.0, specular_ior_level=0.0)
        self.textures = textures
        self.scene = mc.Scene(v, tris, cam, materials=[mat], lights=[sun], textures=textures)


def prog(ops, outputs):
    return tx.TextureProgram(ops=ops, outputs=outputs, registers=1 + max(r for op in ops for r in op.out))


def test08_normal_map_in_tangent_space():
    """Colour (½, ½, 1) leaves N; (1, ½, ½) turns it to T; strength ½ gives normalize(½T + ½N)."""
    q = Quad({})
    pts = tx.ShadingPoints(q.textures, q.scene, np.array([0, 0, 0]), np.full(3, 0.2), np.full(3, 0.2),
                           np.tile([0.0, 0.0, 1.0], (3, 1)))
    color = np.array([[0.5, 0.5, 1.0], [1.0, 0.5, 0.5], [1.0, 0.5, 0.5]])
    n = tx.normal_map(pts, "", np.array([[1.0], [1.0], [0.5]]), color)
    assert n[0] == pytest.approx([0, 0, 1]) and n[1] == pytest.approx([1, 0, 0])
    assert n[2] == pytest.approx([math.sqrt(0.5), 0, math.sqrt(0.5)])


def test09_bump_of_a_linear_height_tilts_by_its_slope():
    """Height h = s·x with Distance d: the normal is normalize(−d·s, 0, 1) whatever the
    footprint (Cycles svm_node_set_bump; checked against Cycles by a render in the add-on tests)."""
    slope, dist = 0.8, 0.5
    ops = [tx.Op("object", (0,)), tx.Op("const", (1,), params={"value": (slope * 3, 0.0, 0.0)}),
           tx.Op("const", (2,), params={"value": (0.0, 0.0, 0.0)}),
           tx.Op("mapping", (3,), (0, 2, 2, 1), {"type": "VECTOR"}),
           tx.Op("to_float", (4,), (3,), {"average": True})]
    bump = [tx.Op("const", (5,), params={"value": 1.0}), tx.Op("const", (6,), params={"value": dist}),
            tx.Op("normal", (7,)), tx.Op("const", (8,), params={"value": 0.1}),
            tx.Op("bump", (9,), (5, 6, 7, 8), {"height_ops": ops, "height": 4})]
    q = Quad({0: prog(bump, {"normal": 9})})
    g = gather_points(q.scene, Tracer(q.scene.vertices, q.scene.triangles))
    expected = np.array([-dist * slope, 0, 1]) / math.hypot(dist * slope, 1)
    assert g.hit.all()
    assert np.abs(g.normal - expected).max() < 1e-5
    assert np.abs(g.smooth_normal - [0, 0, 1]).max() < 1e-6


def test10_a_checker_plane_renders_base_over_pi_times_irradiance():
    """A diffuse plane (no specular layer) under a sun of E = 2 W/m² overhead, its Base Color a
    checker on UV × 2 of (0.9, 0.6, 0.3) and (0.1, 0.2, 0.4): each pixel is base/π · E."""
    c1, c2 = (0.9, 0.6, 0.3), (0.1, 0.2, 0.4)
    ops = [tx.Op("uv", (0,)), tx.Op("const", (1,), params={"value": c1}),
           tx.Op("const", (2,), params={"value": c2}), tx.Op("const", (3,), params={"value": 2.0}),
           tx.Op("checker", (4, 5), (0, 1, 2, 3))]
    q = Quad({0: prog(ops, {"base_color": 4})}, width=8)
    out = mc.render(q.scene, mc.RenderSettings(method="exhaustive", indirect=False))
    img = out.passes["Combined"][..., :3]
    # Pixel (i, j) centre at u = (i + ½)/8: the checker cell ⌊2u⌋ + ⌊2v⌋ (+ z cell 0).
    i = (np.arange(8) + 0.5) / 8
    cells = (np.floor(2 * i)[None, :] + np.floor(2 * i)[:, None]) % 2
    # fac = ((x%2 == y%2) == z%2) with z = 0: fac 1 where x, y cells differ.
    expected = np.where(cells[..., None] == 1, c1, c2) / math.pi * 2.0
    assert np.abs(img - expected).max() < 1e-5


def test11_texel_rows_are_clamped_and_finite():
    """Values outside the model's domain are clamped as Scene clamps materials (a base colour
    above 1 stays, as Cycles keeps it); NaN becomes 0."""
    ops = [tx.Op("const", (0,), params={"value": (2.0, -1.0, float("nan"))}),
           tx.Op("const", (1,), params={"value": 5.0}), tx.Op("const", (2,), params={"value": -3.0})]
    q = Quad({0: prog(ops, {"base_color": 0, "roughness": 1, "emission_color": 0, "emission_strength": 2})})
    textured, rows, _, _ = tx.shade_points(q.scene, np.array([0]), np.array([0.2]), np.array([0.2]),
                                           np.array([[0.0, 0.0, 1.0]]))
    assert textured[0]
    assert rows[0, :5] == pytest.approx([2.0, 0.0, 0.0, 0.0, 1.0])
    # emission (2, −1, 0) × −3 = (−6, 3, 0): negative light is not rendered, the channel is 0
    assert rows[0, 5:] == pytest.approx([0.0, 3.0, 0.0])


@pytest.mark.parametrize("method", ["lightcuts", "mdlc"])
def test12_cuts_on_textured_points_stay_within_the_threshold(method):
    """Lightcuts and mdlc bound each cluster with the gather point's own Bsdf — its texel
    base colour, roughness and metallic (a checker of a rough dielectric, roughness 0.9, and a
    metal of roughness 0.3) — so against exhaustive on the same 400 lights almost every pixel
    is within the 2 % threshold. (A mirror-like metal is left out: mdlc exceeds its threshold
    there with or without textures, 31 % of pixels over 2 % for a constant roughness-0 metal.)"""
    rng = np.random.default_rng(12)
    ops = [tx.Op("uv", (0,)), tx.Op("const", (1,), params={"value": (0.9, 0.6, 0.3)}),
           tx.Op("const", (2,), params={"value": (0.2, 0.3, 0.9)}), tx.Op("const", (3,), params={"value": 3.0}),
           tx.Op("checker", (4, 5), (0, 1, 2, 3)),
           tx.Op("invert", (6,), (5, 5)), tx.Op("const", (7,), params={"value": 0.6}),
           tx.Op("const", (8,), params={"value": 0.3}),
           tx.Op("math", (9,), (6, 7, 8), {"operation": "MULTIPLY_ADD", "use_clamp": True})]
    q = Quad({0: prog(ops, {"base_color": 4, "metallic": 5, "roughness": 9})}, width=24)
    scene = q.scene
    scene.lights = [mc.Light(name=f"L{i}", type="POINT", power=float(rng.uniform(5, 50)),
                             color=tuple(rng.uniform(0.3, 1.0, 3)),
                             matrix_world=np.array([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]], np.float64))
                    for i, (x, y, z) in enumerate(np.column_stack([rng.uniform(-2, 2, (400, 2)), rng.uniform(0.3, 2.0, 400)]))]
    ref = mc.render(scene, mc.RenderSettings(method="exhaustive", indirect=False, spp=4 if method == "mdlc" else 1))
    out = mc.render(scene, mc.RenderSettings(method=method, indirect=False, spp=4 if method == "mdlc" else 1))
    a, b = out.passes["Combined"][..., :3], ref.passes["Combined"][..., :3]
    lum = lambda x: x @ np.array([0.2126, 0.7152, 0.0722])
    rel = np.abs(lum(a) - lum(b)) / lum(b)
    assert lum(b).min() > 0 and np.all(np.isfinite(a))
    assert np.mean(rel > 0.02) < 0.05 and rel.mean() < 0.01, (np.mean(rel > 0.02), rel.mean())


def test13_a_textured_mirror_keeps_only_its_textured_diffuse_base():
    """A mirror-smooth material's lobes are traced by camera paths (specular.py), so the point
    lights see only its diffuse base; a textured point of it gets the same treatment from its
    texels (base·(1 − metallic)·(1 − transmission), no metal lobe), or its lobe would be
    counted twice. A rough material's texel row is its texels unchanged."""
    from types import SimpleNamespace
    from manyl_core.materials import material_rows, textured_rows
    mirror = mc.Material(name="mirror", base_color=(0.9, 0.9, 0.9), metallic=1.0, roughness=0.0)
    rough = mc.Material(name="rough", base_color=(0.5, 0.5, 0.5), metallic=0.5, roughness=0.5)
    rows = material_rows(SimpleNamespace(materials=[mirror, rough]))
    assert rows[0, 3] == 0.0 and rows[0, 0:3].max() == 0.0       # a full metal mirror: no base left
    texel = np.zeros((2, 8), np.float32)
    texel[:, 0:5] = [0.6, 0.4, 0.2, 0.25, 0.0]                     # base, metallic 0.25, roughness 0
    out, idx = textured_rows(rows, np.array([0, 1]), np.array([True, True]), texel)
    assert list(idx) == [2, 3]
    assert out[2, 0:3] == pytest.approx(np.array([0.6, 0.4, 0.2]) * 0.75)
    assert out[2, 3] == 0.0 and out[2, 6] == 0.0                    # no metal lobe, no layer
    assert out[3, 0:5] == pytest.approx(texel[1, 0:5])
