"""The engine as Blender runs it: Render button path (bpy.ops.render.render), passes in a
multilayer EXR, errors reported without crashing, the headless command."""
import json
import math
import subprocess
import sys
from pathlib import Path

import bpy
import numpy as np
import pytest

import blender_render as br
from addon import engine

ROOT = Path(__file__).resolve().parents[2]


def small_scene(scene):
    br.add_plane("Ground", size=6.0, material=br.diffuse_material("g", (0.5, 0.5, 0.5)))
    br.add_camera((0, -3, 3), (math.radians(45), 0, 0), 32, 24)
    br.add_light("Point", "POINT", (0, 0, 2), energy=100.0)
    scene.render.engine = "MANYLIGHTS"


read_multilayer = br.read_multilayer  # shared with the other add-on tests


def test01_multilayer_exr_has_every_pass(scene, tmp_path):
    small_scene(scene)
    br.set_multilayer_output(scene, tmp_path / "out.exr")
    bpy.ops.render.render(write_still=True)
    channels = read_multilayer(tmp_path / "out.exr")
    names = " ".join(channels)
    for name in engine.PASSES:
        assert name in names, f"pass {name} missing from the EXR ({names})"
    for key, pixels in channels.items():
        assert np.all(np.isfinite(pixels)), key
    combined = [v for k, v in channels.items() if "Combined" in k]
    assert max(float(np.max(c)) for c in combined) > 0.01


def test02_unsupported_camera_is_reported_not_a_crash(scene, tmp_path):
    """A panoramic camera cannot be rendered: the engine reports it by name and still ends
    its result, so writing the multilayer EXR does not crash Blender (docs/BLENDER_NOTES.md)."""
    small_scene(scene)
    scene.camera.data.type = "PANO"
    br.set_multilayer_output(scene, tmp_path / "pano.exr")
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError:
        pass  # error_set makes the operator report failure
    assert "camera 'Camera'" in engine.LAST_STATS.get("error", "")
    assert "PANO" in engine.LAST_STATS["error"]


def test03_engine_error_names_the_problem(scene, tmp_path):
    small_scene(scene)
    bpy.data.objects["Point"].data.energy = -10.0  # a negative light is refused
    br.set_multilayer_output(scene, tmp_path / "neg.exr")
    try:
        bpy.ops.render.render(write_still=True)
    except RuntimeError:
        pass
    assert "negative light" in engine.LAST_STATS.get("error", "")
    assert "Point" in engine.LAST_STATS["error"]


def test04_headless_command_writes_exr_png_and_stats(tmp_path):
    out = tmp_path / "cb.exr"
    stats = tmp_path / "stats.json"
    result = subprocess.run([sys.executable, "-m", "addon.headless", "-o", str(out), "--resolution", "40x40",
                             "--method", "exhaustive", "--stats", str(stats)],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert out.exists() and out.with_suffix(".png").exists()
    data = json.loads(stats.read_text())
    assert data["method"] == "exhaustive" and data["lights"] >= 1 and data["shadow_rays"] > 0
    channels = read_multilayer(out)
    assert any("Combined" in k for k in channels)
    # Progress on stderr (stage and tiles, an ETA once two tiles are done); a short summary
    # on stdout, the whole record only in --stats. The one tile is shaded twice, its centres
    # then its edge pixels' samples, and the count says so from the start (it never goes back).
    assert "exporting scene" in result.stderr and "tile 1/2" in result.stderr and "tile 2/2" in result.stderr
    assert "not available" not in result.stderr   # the engine is registered before the file opens
    assert "method exhaustive:" in result.stdout and "shadow rays" in result.stdout
    assert len(result.stdout) < 3000 and "{" not in result.stdout


def test04b_summary_is_short_for_thousands_of_emitters():
    """A 4,096-light scene's statistics list every emitter; the printed summary does not."""
    from addon.headless import summary
    stats = {"method": "lightcuts", "lights": 4096, "lights_per_kind": {"omni": 4096},
             "emitters": [{"name": f"P{i}", "kind": "POINT"} for i in range(4096)],
             "skipped": [f"thing {i}" for i in range(40)], "gather_points": 10, "shadow_rays": 100,
             "shadow_rays_per_gather_point": 10.0, "lightcuts": {"average_cut_size": 12.5},
             "times_s": {"shade": 1.0}}
    text = summary(stats)
    assert len(text) < 1500 and "average cut 12.5" in text and "and 35 more" in text


def test04c_edge_samples_by_default_and_spp_flags(scene, tmp_path):
    """Anti-aliasing by default (edges.py): the panel's Edge Samples is 9, and a headless render
    with no sample flags uses it; `--spp N` keeps meaning N samples at every pixel (--spp 1: the
    centres alone) unless --edge-spp is given too."""
    from addon.headless import apply_settings, parse_args
    s = scene.manyl
    assert (s.spp, s.edge_spp) == (1, 9) and engine.render_settings(s, scene=scene).edge_samples() == 9
    apply_settings(scene, parse_args(["--spp", "1"]))
    assert (s.spp, s.edge_spp) == (1, 0) and engine.render_settings(s, scene=scene).edge_samples() == 0
    apply_settings(scene, parse_args(["--spp", "1", "--edge-spp", "4"]))
    assert engine.render_settings(s, scene=scene).edge_samples() == 4
    stats = tmp_path / "s.json"
    result = subprocess.run([sys.executable, "-m", "addon.headless", "-o", str(tmp_path / "e.exr"), "--resolution",
                             "48x48", "--method", "lightcuts", "--stats", str(stats)],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    edge = json.loads(stats.read_text())["edge_sampling"]
    assert edge["edge_spp"] == 9 and 0 < edge["fraction"] < 0.8, edge
    assert "edge samples" in result.stdout


def test05_headless_rejects_bad_flags(tmp_path):
    result = subprocess.run([sys.executable, "-m", "addon.headless", "--resolution", "big"],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0 and "--resolution" in (result.stderr + result.stdout)
    result = subprocess.run([sys.executable, "-m", "addon.headless", str(tmp_path / "missing.blend")],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "does not exist" in result.stderr
    result = subprocess.run([sys.executable, "-m", "addon.headless", "-o", str(tmp_path / "r.png")],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "must name an .exr file" in result.stderr


@pytest.mark.parametrize("flags, message", [
    (["--threshold", "2"], "--threshold 2 is out of range (a fraction: 0.02 means 2 %"),
    (["--threshold", "-0.01"], "--threshold -0.01 is out of range"),
    (["--spp", "0"], "--spp 0 is out of range: it must be at least 1"),
    (["--bounces", "99"], "--bounces 99 is out of range: it must be 0 … 16"),
    (["--resolution", "1x1"], "each side must be at least 4 pixels"),
])
def test05b_headless_rejects_values_blender_would_clamp(tmp_path, flags, message):
    """A value outside a setting's range is an error naming the flag, not silently clamped
    (--threshold 2 meant as 2 % would otherwise render at 50 %)."""
    result = subprocess.run([sys.executable, "-m", "addon.headless", "-o", str(tmp_path / "r.exr"), *flags],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0 and message in result.stderr
    assert not (tmp_path / "r.exr").exists()


def test05c_headless_error_rule_and_measured_error(tmp_path):
    """--error-rule reaches lightcuts, and the render measures its own error (stats JSON)."""
    stats = tmp_path / "s.json"
    result = subprocess.run([sys.executable, "-m", "addon.headless", "-o", str(tmp_path / "r.exr"), "--resolution",
                             "24x24", "--method", "lightcuts", "--error-rule", "pixel", "--stats", str(stats)],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    s = json.loads(stats.read_text())
    assert s["lightcuts"]["error_rule"] == "pixel"
    m = s["measured_error"]
    assert m["pixels"] >= 64 and 0 <= m["mean_rel_err"] < 0.05 and m["seconds"] > 0
    # --mdlc-error-rule reaches mdlc (its default is the pixel rule).
    for flags, rule in (([], "pixel"), (["--mdlc-error-rule", "cluster"], "cluster")):
        result = subprocess.run([sys.executable, "-m", "addon.headless", "-o", str(tmp_path / "m.exr"), "--resolution",
                                 "16x16", "--method", "mdlc", "--spp", "4", *flags, "--stats", str(stats)],
                                cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr[-2000:]
        assert json.loads(stats.read_text())["mdlc"]["error_rule"] == rule


def test07_defaults_follow_cycles(scene):
    """A scene never rendered with this engine renders as Cycles would: indirect light on, the
    scene's Cycles diffuse bounces (4 by default), the clamp derived from the VPL footprint;
    what the user sets on the panel (or with a build.py flag) wins."""
    s = scene.manyl
    settings = engine.render_settings(s, scene=scene)
    assert settings.indirect and settings.bounces == 4 and settings.clamp is None
    scene.cycles.diffuse_bounces = 2
    assert engine.render_settings(s, scene=scene).bounces == 2
    scene.cycles.max_bounces = 1   # Cycles stops at the total
    assert engine.render_settings(s, scene=scene).bounces == 1
    s.bounces, s.clamp = 3, 0.0
    settings = engine.render_settings(s, scene=scene)
    assert settings.bounces == 3 and settings.clamp == 0.0
