"""Emitters closer to a surface than their samples' spacing (issue 12), rendered with the
default settings through the Render-button path (no clamp: indirect on, 4 bounces, the VPL
clamp at its footprint default) against Cycles with 4 diffuse bounces: emissive window panes
1–10 cm in front of a facade, and an area light 5 cm above a floor. Area samples are discs of
their footprint (footprint.h), so the surfaces beside them see a patch, not a spike."""
import numpy as np
import pytest

import blender_render as br
import cycles_reference as cr
from blend_scenes import light_scenes as ls
from blend_scenes.make_light_scenes import build_spec
from stats import luminance, relative_rmse

CYCLES_SAMPLES = 2048


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["windows", "floor_light"])
def test01_near_field_matches_cycles(kind):
    """Relative RMSE ≤ 5 % and no pixel above 2× Cycles' (pixels darker than 1 % of the mean
    are measured against that floor). Measured (48×36): windows 1.8 %, worst pixel 1.18×;
    floor light 0.36 %, 1.01× (point samples, before footprints: 2.1 %, 1.92× / 0.4 %, 1.01×)."""
    scene = build_spec(ls.near_field_spec(kind))
    br.ensure_registered()
    cr.centres_only(scene)   # else the panel's defaults: nothing set
    ours = br.render_array(scene, "MANYLIGHTS")
    cycles = cr.render_cycles(scene, samples=CYCLES_SAMPLES, max_bounces=4)
    assert np.all(np.isfinite(ours)) and ours.mean() > 1e-3
    rmse = relative_rmse(ours, cycles)
    lo, lc = luminance(ours), luminance(cycles)
    worst = float((lo / np.maximum(lc, 0.01 * lc.mean())).max())
    print(f"{kind}: relative RMSE {rmse:.4f}, worst pixel {worst:.3f}× Cycles")
    assert rmse <= 0.05 and worst <= 2.0
