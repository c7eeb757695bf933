"""Auto uses the measured error (methods.refine_auto): when the render's own check finds the
mean relative error above the threshold, Auto renders the offending tiles again with a tighter
threshold and a larger max cut, measures again on other pixels, and says what it did; an
explicitly chosen method only warns."""
from __future__ import annotations

import numpy as np
import pytest

import manyl_core as mc
from scenes import cornell_box
from stats import mean_relative_error

BASE = dict(light_budget=3000, tile_size=8, error_budget=100.0)   # every one of the 256 pixels checked


@pytest.fixture(scope="module")
def box():
    scene = cornell_box(48, 48, light="area")
    ex = mc.render(scene, mc.RenderSettings(method="exhaustive", **BASE))
    return scene, ex.passes["Direct"] + ex.passes["Indirect"], ex.passes["Depth"][..., 0] < 1e9


def image(out):
    return out.passes["Direct"] + out.passes["Indirect"]


def test01_auto_refines_the_tiles_whose_checked_pixels_miss_the_threshold(box):
    """max_cut 40 stops cuts short (lightcuts alone: ~3 % mean error against exhaustive, above the
    2 % threshold). Auto re-renders the tiles holding a checked pixel over 2 % (not all of
    them), the measured error on fresh pixels is below the threshold and agrees with the full
    comparison, and the tiles it kept are those of the lightcuts render, bit for bit."""
    scene, ref, seen = box
    # Walter's rule: with the pixel rule's larger cuts, max cut 40 misses 2 % in every tile.
    plain = mc.render(scene, mc.RenderSettings(method="lightcuts", max_cut=40, error_rule="cluster", **BASE))
    auto = mc.render(scene, mc.RenderSettings(method="auto", max_cut=40, error_rule="cluster", **BASE))
    e_plain = mean_relative_error(image(plain)[seen], ref[seen])
    e_auto = mean_relative_error(image(auto)[seen], ref[seen])
    a = auto.stats["auto"]
    assert "auto" not in plain.stats and plain.stats["measured_error"]["mean_rel_err"] > 0.02
    assert a["measured_before"]["mean_rel_err"] == pytest.approx(plain.stats["measured_error"]["mean_rel_err"])
    assert 0 < a["refined_tiles"] < a["tiles"] == 36
    assert a["refined_threshold"] == pytest.approx(0.005) and a["refined_max_cut"] == 160
    assert e_plain > 0.02 and e_auto < 0.02 and e_auto < e_plain / 3, (e_plain, e_auto)
    m = auto.stats["measured_error"]
    assert m["mean_rel_err"] < 0.02 and "error_warning" not in auto.stats
    assert e_auto / 1.5 <= m["mean_rel_err"] <= e_auto * 1.5, (m["mean_rel_err"], e_auto)
    assert "exceeded the threshold (2 %)" in a["note"] and f"{a['refined_tiles']} of 36 tiles" in a["note"]
    # The shadow rays of both passes are counted; the kept tiles are the first render's.
    assert auto.stats["shadow_rays"] == plain.stats["shadow_rays"] + a["shadow_rays"]
    same = np.all(image(auto) == image(plain), axis=-1)
    assert 0 < same.mean() < 1
    for name in ("Emission", "Normal", "Depth"):
        np.testing.assert_array_equal(auto.passes[name], plain.passes[name], err_msg=name)


def test02_still_above_after_refining_is_a_warning(box):
    """max_cut 2 → 8 is still far above 2 %: Auto says it refined, and the warning stays."""
    scene, _, _ = box
    out = mc.render(scene, mc.RenderSettings(method="auto", max_cut=2, **BASE))
    assert out.stats["auto"]["refined_tiles"] >= 1
    assert out.stats["measured_error"]["mean_rel_err"] > 0.02
    assert "exceeds the threshold" in out.stats["error_warning"]


def test03_no_refinement_below_the_threshold(box):
    scene, _, _ = box
    out = mc.render(scene, mc.RenderSettings(method="auto", **BASE))
    assert out.stats["method"] == "lightcuts" and "auto" not in out.stats
    assert out.stats["measured_error"]["mean_rel_err"] < 0.02
