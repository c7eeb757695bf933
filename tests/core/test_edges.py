"""Edge sampling (edges.py, RenderSettings.edge_spp): with spp 1, the pixels whose centre value
differs from a neighbour's get filter samples, the others keep their centre, within a budget;
the image does not depend on the tiles, the self-check measures what was rendered, and at the
edges it is much closer to a converged filtered render than the centres are."""
from __future__ import annotations

import numpy as np
import pytest

import manyl_core as mc
from manyl_core.edges import choose_samples, image_contrast, samples_for
from manyl_core.render import Renderer
from scenes import cornell_box
from stats import edge_error, sharp_edges

W, H = 40, 32


def step_image(width, height, column, low=1.0, high=3.0):
    """H×W×3: `low` left of `column`, `high` from it on."""
    v = np.where(np.arange(width) < column, low, high).astype(np.float64)
    return np.broadcast_to(v[None, :, None], (height, width, 3)).copy()


def test01_contrast_finds_both_sides_of_a_step_and_nothing_else():
    x = np.arange(W)[None, :].repeat(H, axis=0)
    for scale in (1.0, 1e-6, 1e6):   # scale-free
        c = image_contrast(step_image(W, H, 17) * scale)
        assert np.allclose(c[(x == 16) | (x == 17)], 0.5)   # |1 − 3| / (1 + 3)
        assert np.all(c[(x != 16) & (x != 17)] == 0.0)
    # A smooth ramp of 1 % a pixel and a black image set nothing off.
    ramp = np.broadcast_to((1.01 ** np.arange(W))[None, :, None], (H, W, 3))
    assert image_contrast(ramp).max() < 0.01
    assert image_contrast(np.zeros((H, W, 3))).max() == 0.0
    # One channel is enough: a red/green edge of equal luminance; a diagonal neighbour counts.
    rg = np.zeros((H, W, 3))
    rg[..., 0] = x < 5
    rg[..., 1] = 1.0 - rg[..., 0]
    assert image_contrast(rg)[3, 4] == 1.0
    dot = np.ones((H, W, 3))
    dot[10, 10] = 3.0
    c = image_contrast(dot)
    assert c[11, 11] == 0.5 and c[12, 12] == 0.0


def test02_samples_grow_with_the_contrast():
    n = samples_for(np.array([0.0, 0.2, 0.21, 0.5, 0.51, 1.0]), 0.2, 9)
    assert n.tolist() == [1, 1, 4, 4, 9, 9]
    assert samples_for(np.array([0.3, 0.6]), 0.2, 2).tolist() == [2, 2]   # never above edge_spp


def test03_the_budget_keeps_the_strongest_edges():
    """choose_samples: within the budget it is samples_for; over it the weak and then the
    weaker strong edges drop to 4, and past 4 each only the highest contrasts keep samples;
    the samples never exceed budget × pixels."""
    rng = np.random.default_rng(3)
    c = rng.uniform(0.0, 1.0, 1000)
    free = samples_for(c, 0.2, 9)
    assert np.array_equal(choose_samples(c, 0.2, 9, 0.0), free)   # 0: no budget
    assert np.array_equal(choose_samples(c, 0.2, 9, 100.0), free)
    for budget in (6.0, 4.0, 1.0, 0.5, 0.01):
        n = choose_samples(c, 0.2, 9, budget)
        assert n[n > 1].sum() <= budget * len(c), budget
        assert set(np.unique(n)) <= {1, 4, 9} and np.all(n[c <= 0.2] == 1)
        order = np.argsort(c)   # monotone: never more samples than a pixel of higher contrast
        assert np.all(np.diff(n[order]) >= 0), budget
    n = choose_samples(c, 0.2, 9, 1.0)   # ~800 flagged × 4 > 1000: the 250 strongest keep 4
    assert np.sum(n == 4) == 250 and np.sum(n == 9) == 0
    assert c[n == 4].min() > c[(n == 1) & (c > 0.2)].max()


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
    the contrast of the centre render's 3×3 neighbourhood asks for, at tile borders too."""
    r = Renderer(box, settings(edge_spp=9, tile_size=16, edge_budget=0.0))
    out = r.run()
    centre = mc.render(box, settings())
    uniform = mc.render(box, settings(spp=9))
    n = r.pixel_spp.reshape(H, W)
    assert out.stats["edge_sampling"]["pixels_by_samples"] == {int(k): int(np.sum(n == k)) for k in np.unique(n)}
    img, c, u = (o.passes["Combined"] for o in (out, centre, uniform))
    assert np.array_equal(img[n == 9], u[n == 9])
    assert np.array_equal(img[n == 1], c[n == 1])
    assert not np.array_equal(img[n == 4], c[n == 4])
    # The counts are those of the centre image's contrast (the image's decision, not a tile's).
    assert np.array_equal(n, samples_for(image_contrast(c[..., :3]).ravel(), 0.2, 9).reshape(H, W))
    assert not out.stats["edge_sampling"]["budget_bound"]
    assert 0.05 < np.mean(n > 1) < 0.8 and np.sum(n == 1) > 0.2 * W * H


@pytest.mark.parametrize("rule", ["cluster", "pixel"])
def test05_image_does_not_depend_on_the_tiles_or_a_region(box, rule):
    """The samples are chosen from the whole image of centres, so tiles of 7 and 64 pixels render
    the same image bit for bit, and a region the same pixels: it shades the centres of a
    one-pixel ring around itself for its border pixels' test (lightcuts, both error rules: the
    pixel rule's fresh draws are keyed by each sample; with indirect light; no budget, which
    would be the region's)."""
    s = settings(method="lightcuts", error_rule=rule, indirect=True, vpls=800, edge_spp=9, edge_budget=0.0)
    whole = mc.render(box, s)
    small = mc.render(box, mc.RenderSettings(**{**s.as_dict(), "tile_size": 7}))
    region = (3, 5, 29, 23)
    part = mc.render(box, s, region=region)
    x0, y0, x1, y1 = region
    for name, image in whole.passes.items():
        np.testing.assert_array_equal(small.passes[name], image, err_msg=name)
        np.testing.assert_array_equal(part.passes[name], image[y0:y1, x0:x1], err_msg=name)
    assert whole.stats["edge_sampling"]["edge_pixels"] > 0


def test05b_the_budget_bounds_the_samples(box):
    """At the default budget (1 filter sample per pixel in all) the box at 40×32, mostly edges,
    stays within it, the stats say the budget bound, and the samples went to the strongest
    edges; without a budget it asks for more."""
    r = Renderer(box, settings(edge_spp=9))
    out = r.run()
    n = r.pixel_spp
    assert n[n > 1].sum() <= W * H and out.stats["edge_sampling"]["budget_bound"]
    free = Renderer(box, settings(edge_spp=9, edge_budget=0.0))
    free.run()
    m = free.pixel_spp
    assert m[m > 1].sum() > W * H
    assert np.all(n <= m)


def test06_the_self_check_renders_the_same_samples(box):
    """measured_error re-renders its pixels exhaustively with each pixel's own samples: for
    lightcuts it stays at lightcuts' error (it would be the edges' whole aliasing error, tens of
    per cent on the silhouettes, if the check took the centres)."""
    s = settings(method="lightcuts", edge_spp=9, edge_budget=0.0, error_pixels=400, error_budget=10.0)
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
    edged = mc.render(box, settings(edge_spp=9, edge_budget=0.0)).passes["Combined"][..., :3]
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
    with pytest.raises(ValueError, match="edge_budget"):
        settings(edge_budget=-1.0)
    with pytest.raises(ValueError, match="edge_contrast"):
        settings(edge_contrast=0.0)
    assert settings(edge_spp=9, spp=4).edge_samples() == 0
    out = mc.render(box, settings(edge_spp=9, spp=4))
    assert out.stats["edge_sampling"].startswith("off: spp 4")
    assert mc.render(box, settings()).stats["edge_sampling"] == "off"
    mrcs = mc.render(box, settings(method="mrcs", edge_spp=9, rows=50, columns=100)).stats
    assert mrcs["edge_sampling"].startswith("off: mrcs") and mrcs["pixel_filter"] == "pixel centre"


def test09_esc_during_the_edge_pass_leaves_no_holes(box):
    """Esc after the first tile of the second pass: the render stops, and every pixel keeps a
    value — its filter samples' where its tile was done, else its centre (a tile's edge pixels
    give up their centres only when its filter samples arrive)."""
    s = settings(edge_spp=9, edge_budget=0.0, tile_size=8)
    centre = mc.render(box, settings(tile_size=8)).passes["Combined"]
    tiles = -(-W // 8) * -(-H // 8)
    state = {"stop": False, "calls": []}

    def on_tile(out, done, total):
        state["calls"].append((done, total))
        state["stop"] = done > tiles   # the first tile of the edge pass is in

    out = mc.render(box, s, on_tile=on_tile, should_stop=lambda: state["stop"])
    assert out.cancelled and any(done > tiles for done, _ in state["calls"])
    assert state["calls"][-1][0] < state["calls"][-1][1]   # stopped before the last tile
    progress = [done / total for done, total in state["calls"]]
    assert progress == sorted(progress), "the progress went back between the passes"
    image = out.passes["Combined"][..., :3]
    assert np.all(np.isfinite(image))
    lit = centre[..., :3].max(axis=2) > 0
    assert np.all(image.max(axis=2)[lit] > 0)
