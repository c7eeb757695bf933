"""The pixel filter against Cycles (gather.py, filter_table): at spp > 1 the add-on spreads its
camera samples by the scene's Cycles film filter, so silhouette and shadow edges are as soft as
Cycles' — closer to Cycles there than the box filter the renderer used before."""
import math

import pytest

import blender_render as br
import cycles_reference as cr
from blend_scenes.make_light_scenes import diffuse_material
from stats import edge_error, sharp_edges

CYCLES_SAMPLES = 1024


def edge_scene(scene):
    """A red box on a grey ground under a point light of radius 0 (hard shadow), 48×36."""
    br.add_plane("Ground", size=8.0, material=diffuse_material("g", (0.5, 0.5, 0.5)))
    br.add_box("Box", 0.5, 0.5, 1.0, diffuse_material("b", (0.7, 0.3, 0.2)), location=(0.2, 0.3, 0))
    br.add_camera((0, -4, 3), (math.radians(55), 0, math.radians(8)), 48, 36)
    br.add_light("Point", "POINT", (1.5, -1, 3), energy=300.0, shadow_soft_size=0.0)
    scene.render.engine = "MANYLIGHTS"
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False


@pytest.mark.slow
@pytest.mark.parametrize("kind,width", [("BLACKMAN_HARRIS", 1.5), ("GAUSSIAN", 1.5)])
def test01_edges_agree_with_cycles_better_than_the_box_filter(scene, kind, width):
    """Blackman-Harris 1.5 px (Blender's default) and Gaussian 1.5 px, spp 256, direct light: on
    the pixels of sharp edges (3×3 neighbourhood of Cycles' image spanning > 1.5× in luminance) our image is closer
    to Cycles' (1024 samples, same filter) than with the box filter, by ≥ 2×; away from the edges
    both agree with Cycles. Measured: on 392 edge pixels the mean absolute difference from
    Cycles is 0.57 % of their mean (Blackman-Harris) against 3.82 % (box); 0.01 % / 0.02 % on
    the 1,308 flat pixels. Gaussian 1.5 px: 0.53 % against 2.44 % (388 edge pixels)."""
    edge_scene(scene)
    scene.manyl.spp = 256
    cycles = cr.render_cycles(scene, CYCLES_SAMPLES, pixel_filter=(kind, width))
    assert scene.cycles.pixel_filter_type == kind   # the add-on reads it from here
    ours = br.render_array(scene, "MANYLIGHTS")
    scene.cycles.pixel_filter_type = "BOX"
    box = br.render_array(scene, "MANYLIGHTS")
    edges, flat = sharp_edges(cycles)
    e_bh, e_box = edge_error(ours, cycles, edges), edge_error(box, cycles, edges)
    f_bh, f_box = edge_error(ours, cycles, flat), edge_error(box, cycles, flat)
    print(f"edge pixels {int(edges.sum())}: mean abs. difference / mean, {kind} {e_bh:.4f}, box {e_box:.4f}; "
          f"flat pixels {int(flat.sum())}: {f_bh:.4f} / {f_box:.4f}")
    assert edges.sum() > 50
    assert e_bh * 2 <= e_box
    assert f_bh < 0.005 and f_box < 0.005


def test02_the_scene_s_cycles_film_filter_reaches_the_render_settings(scene):
    """Blender's default film is Blackman-Harris 1.5 px; Gaussian keeps its width; the box is
    one pixel whatever the width (as Blender's sync gives it to Cycles)."""
    from addon import engine
    s = engine.render_settings(scene.manyl, scene=scene)
    assert (s.pixel_filter, s.filter_width) == ("blackman_harris", 1.5)
    scene.cycles.pixel_filter_type, scene.cycles.filter_width = "GAUSSIAN", 2.0
    s = engine.render_settings(scene.manyl, scene=scene)
    assert (s.pixel_filter, s.filter_width) == ("gaussian", 2.0)
    scene.cycles.pixel_filter_type = "BOX"
    assert engine.render_settings(scene.manyl, scene=scene).filter_width == 1.0
    assert engine.render_settings(scene.manyl).pixel_filter == "box"   # no scene: the core's default


@pytest.mark.slow
def test03_the_default_edge_samples_bring_the_edges_to_cycles(scene):
    """The add-on's defaults (Samples 1, Edge Samples 9; edges.py) against Cycles (1024 samples,
    Blackman-Harris 1.5 px): on the edge pixels — the box's silhouette and its hard shadow from a
    radius-0 point light, which only the shaded values show — the edge-sampled image is closer
    to Cycles than the pixel centres alone (Edge Samples 0): ≥ 1.5× at the default budget, which
    binds on this small frame (a quarter of it edges), ≥ 2× without a budget; on the flat
    pixels all agree with Cycles within 0.5 %. Measured: on 392 edge pixels 7.82 % (budget) and
    5.96 % (none) against 16.0 % of their mean; 0.04 % on the 1,308 flat pixels."""
    edge_scene(scene)
    assert (scene.manyl.spp, scene.manyl.edge_spp, scene.manyl.edge_budget) == (1, 9, 1.0)
    cycles = cr.render_cycles(scene, CYCLES_SAMPLES, pixel_filter=("BLACKMAN_HARRIS", 1.5))
    ours = br.render_array(scene, "MANYLIGHTS")
    scene.manyl.edge_budget = 0.0
    free = br.render_array(scene, "MANYLIGHTS")
    scene.manyl.edge_spp = 0
    centres = br.render_array(scene, "MANYLIGHTS")
    edges, flat = sharp_edges(cycles)
    e_edge, e_free, e_centre = (edge_error(x, cycles, edges) for x in (ours, free, centres))
    print(f"edge pixels {int(edges.sum())}: edge samples {e_edge:.4f} (no budget {e_free:.4f}), centres "
          f"{e_centre:.4f}; flat pixels {int(flat.sum())}: "
          + " / ".join(f"{edge_error(x, cycles, flat):.4f}" for x in (ours, free, centres)))
    assert edges.sum() > 50
    assert e_edge * 1.5 <= e_centre and e_free * 2 <= e_centre
    assert all(edge_error(x, cycles, flat) < 0.005 for x in (ours, free, centres))
