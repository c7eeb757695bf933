"""Edge sampling (edges.py, RenderSettings.edge_spp): with spp 1, the pixels whose centre value
differs from a neighbour's get filter samples, the others keep their centre; the image is a
function of the pixels alone (tiles, regions), the self-check measures what was rendered, and
at the edges it is much closer to a converged filtered render than the centres are."""
from __future__ import annotations

import numpy as np
import pytest

import manyl_core as mc
from manyl_core.edges import neighbour_contrast, samples_for, with_ring
from manyl_core.render import Renderer
from scenes import cornell_box
from stats import edge_error, sharp_edges

W, H = 40, 32


def step_image(width, height, column, low=1.0, high=3.0):
    """RGB per pixel (row-major from the bottom): `low` left of `column`, `high` from it on."""
    x = np.arange(width * height) % width
    v = np.where(x < column, low, high).astype(np.float64)
    return np.stack([v, v, v], axis=1)


def test01_contrast_finds_both_sides_of_a_step_and_nothing_else():
    pixels = np.arange(W * H)
    for scale in (1.0, 1e-6, 1e6):   # scale-free
        c = neighbour_contrast(pixels, pixels, step_image(W, H, 17) * scale, W, H)
        x = pixels % W
        assert np.allclose(c[(x == 16) | (x == 17)], 0.5)   # |1 − 3| / (1 + 3)
        assert np.all(c[(x != 16) & (x != 17)] == 0.0)
    # A smooth ramp of 1 % a pixel and a black image set nothing off.
    ramp = np.repeat((1.01 ** (pixels % W))[:, None], 3, axis=1)
    assert neighbour_contrast(pixels, pixels, ramp, W, H).max() < 0.01
    assert neighbour_contrast(pixels, pixels, np.zeros((W * H, 3)), W, H).max() == 0.0
    # One channel is enough: a red/green edge of equal luminance.
    rg = np.zeros((W * H, 3))
    rg[:, 0] = np.where(pixels % W < 5, 1.0, 0.0)
    rg[:, 1] = 1.0 - rg[:, 0]
    assert neighbour_contrast(pixels, pixels, rg, W, H)[4] == 1.0


def test02_samples_grow_with_the_contrast():
    n = samples_for(np.array([0.0, 0.2, 0.21, 0.5, 0.51, 1.0]), 0.2, 9)
    assert n.tolist() == [1, 1, 4, 4, 9, 9]
    assert samples_for(np.array([0.3, 0.5]), 0.2, 2).tolist() == [2, 2]   # never above edge_spp


def test03_the_ring_holds_every_neighbour_inside_the_image():
    tile = np.array([0, 1, W, W + 1, W * H - 1])   # two corners of the image
    ring = with_ring(tile, W, H)
    y, x = np.divmod(ring, W)
    assert np.all((x >= 0) & (x < W) & (y >= 0) & (y < H))
    assert set(ring.tolist()) == {0, 1, 2, W, W + 1, W + 2, 2 * W, 2 * W + 1, 2 * W + 2,
                                  W * H - 1, W * H - 2, W * (H - 1) - 1, W * (H - 1) - 2}


@pytest.fixture(scope="module")
def box():
    return cornell_box(W, H, light="area")


def settings(**kw):
    base = dict(method="exhaustive", indirect=False, light_budget=400, seed=2, pixel_filter="blackman_harris",
                filter_width=1.5, error_pixels=0)
    return mc.RenderSettings(**{**base, **kw})


def test04_edge_pixels_are_a_uniform_render_and_the_others_its_centres(box):
    """Bit for bit: a pixel given 9 samples equals the 9-sample render's pixel (the same filter
    samples), a pixel given 1 equals the centre render's; and each pixel's count is the one
    the contrast of the centre render's 3×3 neighbourhood asks for, at tile borders too (tiles
    of 16 pixels, each reading a ring of its neighbours' centres)."""
    r = Renderer(box, settings(edge_spp=9, tile_size=16))
    out = r.run()
    centre = mc.render(box, settings())
    uniform = mc.render(box, settings(spp=9))
    n = r.pixel_spp.reshape(H, W)
    assert out.stats["edge_sampling"]["pixels_by_samples"] == {int(k): int(np.sum(n == k)) for k in np.unique(n)}
    img, c, u = (o.passes["Combined"] for o in (out, centre, uniform))
    assert np.array_equal(img[n == 9], u[n == 9])
    assert np.array_equal(img[n == 1], c[n == 1])
    assert not np.array_equal(img[n == 4], c[n == 4])
    # The counts from the centre image itself (numpy, not edges.py's ring bookkeeping).
    v = c[..., :3].astype(np.float64)
    pad = np.pad(v, ((1, 1), (1, 1), (0, 0)), mode="edge")   # a border pixel's outside: itself, contrast 0
    contrast = np.zeros((H, W))
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            q = pad[1 + dy:1 + dy + H, 1 + dx:1 + dx + W]
            total = v + q
            contrast = np.maximum(contrast, np.where(total > 0, np.abs(v - q) / np.where(total > 0, total, 1), 0).max(2))
    expected = np.where(contrast > 0.5, 9, np.where(contrast > 0.2, 4, 1))
    assert np.mean(n == expected) > 0.995, np.argwhere(n != expected)
    assert 0.05 < np.mean(n > 1) < 0.8 and np.sum(n == 1) > 0.2 * W * H


@pytest.mark.parametrize("rule", ["cluster", "pixel"])
def test05_image_does_not_depend_on_the_tiles_or_a_region(box, rule):
    """The contrast test reads a one-pixel ring beyond the tile, so tiles of 7 and 64 pixels and
    a region render the same pixels bit for bit (lightcuts, both error rules: the pixel rule's
    fresh draws are keyed by each sample, so a ring's centre reads as in its own tile; with
    indirect light)."""
    s = settings(method="lightcuts", error_rule=rule, indirect=True, vpls=800, edge_spp=9)
    whole = mc.render(box, s)
    small = mc.render(box, mc.RenderSettings(**{**s.as_dict(), "tile_size": 7}))
    region = (3, 5, 29, 23)
    part = mc.render(box, s, region=region)
    x0, y0, x1, y1 = region
    for name, image in whole.passes.items():
        np.testing.assert_array_equal(small.passes[name], image, err_msg=name)
        np.testing.assert_array_equal(part.passes[name], image[y0:y1, x0:x1], err_msg=name)
    assert whole.stats["edge_sampling"]["edge_pixels"] > 0


def test06_the_self_check_renders_the_same_samples(box):
    """measured_error re-renders its pixels exhaustively with each pixel's own samples: for
    lightcuts it stays at lightcuts' error (it would be the edges' whole aliasing error, tens of
    per cent on the silhouettes, if the check took the centres)."""
    s = settings(method="lightcuts", edge_spp=9, error_pixels=400, error_budget=10.0)
    out = mc.render(box, s)
    m = out.stats["measured_error"]
    assert m["pixels"] > 300
    assert m["mean_rel_err"] < 0.01, m


def test07_edges_converge_to_the_filtered_image(box):
    """Against a 64-sample render (Blackman–Harris 1.5 px, exhaustive, direct light): on the
    pixels of sharp edges the edge-sampled image is ≥ 2× closer than the centres; away from
    the edges both equal it within 1 %. Measured (40×32, 867 edge pixels): 13.2 % → 4.8 %
    on the edges, 0.74 % → 0.59 % on the flat pixels."""
    ref = mc.render(box, settings(spp=64)).passes["Combined"][..., :3]
    centre = mc.render(box, settings()).passes["Combined"][..., :3]
    edged = mc.render(box, settings(edge_spp=9)).passes["Combined"][..., :3]
    edges, flat = sharp_edges(ref)

    def err(img, where):
        return edge_error(img, ref, where)

    e_centre, e_edged = err(centre, edges), err(edged, edges)
    print(f"edges ({edges.sum()} px): centres {100 * e_centre:.2f} %, edge samples {100 * e_edged:.2f} %; "
          f"flat ({flat.sum()} px): {100 * err(centre, flat):.2f} % / {100 * err(edged, flat):.2f} %")
    assert edges.sum() > 50
    assert e_edged < 0.5 * e_centre
    assert err(centre, flat) < 0.01 and err(edged, flat) < 0.01


def test08_settings_and_stats_say_when_it_is_off(box):
    with pytest.raises(ValueError, match="edge_spp"):
        settings(edge_spp=-1)
    with pytest.raises(ValueError, match="edge_spp must be at most 1024"):
        settings(edge_spp=5000)
    with pytest.raises(ValueError, match="edge_contrast"):
        settings(edge_contrast=0.0)
    assert settings(edge_spp=9, spp=4).edge_samples() == 0
    out = mc.render(box, settings(edge_spp=9, spp=4))
    assert out.stats["edge_sampling"].startswith("off: spp 4")
    assert mc.render(box, settings()).stats["edge_sampling"] == "off"
