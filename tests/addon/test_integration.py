"""The add-on as a user meets it: the extension zip installed into a clean Blender, the panel,
cancelling, progress and warnings, the stock panels and the compositor's sockets, and a real
`blender -b` run (Debian's Blender 3.4 binary, when it is installed)."""
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from types import SimpleNamespace

import bpy
import numpy as np
import OpenEXR
import pytest

import addon
import blender_render as br
from addon import engine, package, properties, ui

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
CORNELL = ROOT / "blend_scenes" / "cornell_box.blend"


@pytest.fixture(scope="module")
def extension_zip(tmp_path_factory):
    """The zip `build.py package` makes, built here from the current sources."""
    return package.build_zip(tmp_path_factory.mktemp("dist"))


def read_exr_passes(path, layer="ViewLayer"):
    """{pass name: H×W×C array} of a multilayer EXR, single-part (3.4) or multipart (5.0)."""
    channels = {}
    with OpenEXR.File(str(path)) as f:
        for part in f.parts:
            prefix = part.name() + "." if part.name() else ""
            for name, channel in part.channels.items():
                channels[prefix + name] = np.asarray(channel.pixels, np.float32)
    out = {}
    for name in engine.PASSES:
        key = f"{layer}.{name}"
        if key in channels:
            image = channels[key]
        else:  # one channel per key: Normal.X, Cut Size.X, Depth.Z (3.4)
            parts = sorted(k for k in channels if k.startswith(key + "."))
            if not parts:
                continue
            image = np.stack([channels[k] for k in parts], axis=-1)
        out[name] = image.reshape(image.shape[0], image.shape[1], -1)
    return out, sorted(channels)


def assert_every_pass(passes, names):
    missing = [name for name in engine.PASSES if name not in passes]
    assert not missing, f"passes {missing} missing from the EXR, which has {names}"
    for name, image in passes.items():
        assert np.all(np.isfinite(image)), f"pass {name} has non-finite values"
    assert float(passes["Combined"][..., :3].max()) > 0.01, "Combined is black"


def test01_extension_zip_installs_and_renders_every_pass(extension_zip, tmp_path):
    """Installed into an empty user folder, the zip alone (its own wheels; the venv's copies
    hidden) renders the Cornell box with every panel property set, into a multilayer EXR."""
    user = tmp_path / "user"
    user.mkdir()
    exr, report_path = tmp_path / "ext.exr", tmp_path / "report.json"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    result = subprocess.run([sys.executable, str(HERE / "extension_render.py"), str(extension_zip),
                             str(CORNELL), str(exr), str(report_path)],
                            env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert report["module"] == "bl_ext.user_default.manylights"
    for name, path in report["files"].items():
        assert path.startswith(report["user"]), f"{name} was imported from {path}, not the zip"
    assert "error" not in report["stats"], report["stats"]
    s, v = report["settings"], report["values"]
    assert s["method"] == "exhaustive" and s["threshold"] == pytest.approx(v["threshold"] / 100)
    assert s["error_rule"] == v["error_rule"].lower()
    assert s["mdlc_error_rule"] == v["mdlc_error_rule"].lower()
    for key in ("share_cut", "max_cut", "rows", "columns", "light_budget", "indirect", "vpls", "bounces", "clamp",
                "spp", "edge_spp", "edge_contrast", "edge_budget", "seed"):
        assert s[key] == v[key], f"panel property {key} reached the core as {s[key]!r}, set {v[key]!r}"
    assert report["passes"] == list(engine.PASSES)
    passes, names = read_exr_passes(exr)
    assert_every_pass(passes, names)
    assert passes["Combined"].shape[:2] == (64, 64)  # 25 % of 256 × 256


def test01b_extension_zip_has_no_test_code_and_no_unused_wheel(extension_zip):
    """The zip ships the add-on's modules and exactly the wheels it imports (manyl_core and
    embreex: no OpenEXR, no numpy); the manyl_core wheel holds _core and the Python package but
    not the test-only _testing module (manyl_core/src/testing/) nor any test file."""
    with zipfile.ZipFile(extension_zip) as z:
        names = z.namelist()
        wheels = [n for n in names if n.startswith("wheels/")]
        assert sorted(package.normalize(Path(w).name.split("-")[0]) for w in wheels) == ["embreex", "manyl_core"]
        assert not [n for n in names if "test" in n.lower()], names
        core = next(w for w in wheels if Path(w).name.startswith("manyl_core-"))
        with zipfile.ZipFile(io.BytesIO(z.read(core))) as wheel:
            inside = wheel.namelist()
    assert any(re.fullmatch(r"manyl_core/_core\..*\.so", n) for n in inside), inside
    assert "manyl_core/render.py" in inside
    assert not [n for n in inside if "test" in n.lower() or "bound_check" in n], inside


class RecordingLayout:
    """A stand-in for UILayout in background mode: records every property drawn and fails on a
    property the data does not have (real Blender only prints an error for that)."""

    def __init__(self, drawn):
        self.drawn = drawn

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, f"the panel draws {name!r}, which {data!r} lacks"
        self.drawn.append(name)

    def column(self, **kwargs):
        return RecordingLayout(self.drawn)

    row = box = split = column

    def label(self, **kwargs):
        pass

    def separator(self, **kwargs):
        pass


def test02_panel_properties_round_trip_and_draw(scene, tmp_path):
    ids = {item[0]: item[3] for item in properties.METHOD_ITEMS}
    assert ids == {"AUTO": 0, "LIGHTCUTS": 1, "MDLC": 2, "MRCS": 3, "EXHAUSTIVE": 4}, \
        "enum indices are stored in .blend files and must never change"
    assert {item[0]: item[3] for item in properties.ERROR_RULE_ITEMS} == {"PIXEL": 0, "CLUSTER": 1}
    s = scene.manyl
    assert (s.threshold, s.max_cut, s.rows, s.columns) == (2.0, 1000, 300, 900)
    values = dict(method="MRCS", threshold=3.5, error_rule="PIXEL", mdlc_error_rule="CLUSTER", share_cut=True, max_cut=77, rows=123, columns=456, light_budget=789,
                  indirect=True, vpls=4321, bounces=3, clamp=12.5, spp=4, seed=99)
    for key, value in values.items():
        setattr(s, key, value)
    path = tmp_path / "props.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    assert bpy.context.scene.manyl.method == "AUTO"
    bpy.ops.wm.open_mainfile(filepath=str(path))
    loaded = bpy.context.scene.manyl
    for key, value in values.items():
        assert getattr(loaded, key) == pytest.approx(value), f"{key} did not survive save/reload"

    # Every property is drawn by one of the panels, and each has a tooltip.
    bpy.context.scene.render.engine = "MANYLIGHTS"
    drawn = []
    context = SimpleNamespace(scene=bpy.context.scene, engine=bpy.context.scene.render.engine)
    for panel in ui.PANELS:
        assert panel.poll(context)
        stand_in = SimpleNamespace(layout=RecordingLayout(drawn))
        if hasattr(panel, "draw_header"):
            panel.draw_header(stand_in, context)
        panel.draw(stand_in, context)
    inherited = {p.identifier for p in bpy.types.PropertyGroup.bl_rna.properties}
    rna = [p for p in loaded.bl_rna.properties if p.identifier not in inherited]
    assert sorted(drawn) == sorted(p.identifier for p in rna)
    for p in rna:
        assert len(p.description) > 20, f"{p.identifier} needs a tooltip"
    assert not ui.MANYL_PT_render.poll(SimpleNamespace(scene=bpy.context.scene, engine="CYCLES"))


def tiled_scene(scene, width, height, lights=1):
    """A plane filling the view under point lights: every pixel is lit."""
    br.add_plane("Ground", size=40.0, material=br.diffuse_material("g", (0.5, 0.5, 0.5)))
    br.add_camera((0, 0, 4), (0, 0, 0), width, height)
    for i in range(lights):
        br.add_light(f"Point{i}" if i else "Point", "POINT", (math.cos(i), math.sin(i), 3), energy=200.0)
    scene.render.engine = "MANYLIGHTS"
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False   # the scene's own lights only (indirect is on by default)


class Recorder:
    """Stands between render_frame and the RenderEngine Blender made: forwards every call,
    records the progress calls, and presses Esc once `break_after` tiles are in. (Methods of
    RenderEngine itself cannot be patched: an instance finds Blender's own first.)"""

    def __init__(self, real, break_after=None):
        self._real, self.break_after = real, break_after
        self.progress, self.stats, self.reports, self.results, self.breaks = [], [], [], 0, []

    def __getattr__(self, name):
        return getattr(self._real, name)

    def update_progress(self, value):
        self.progress.append(value)
        self._real.update_progress(value)

    def update_stats(self, stats, info):
        self.stats.append(info)
        self._real.update_stats(stats, info)

    def update_result(self, result):
        self.results += 1
        self._real.update_result(result)

    def report(self, kind, message):
        self.reports.append((set(kind), message))
        self._real.report(kind, message)

    def test_break(self):
        pressed = self.break_after is not None and len(self.progress) >= self.break_after
        if pressed and not self.breaks:
            self.breaks.append(len(self.progress))
        return pressed or self._real.test_break()


@pytest.fixture
def recorder(monkeypatch):
    """Renders go through a Recorder; `recorder.break_after = 1` presses Esc after a tile."""
    holder = SimpleNamespace(break_after=None, last=None)

    def render(self, depsgraph):
        holder.last = Recorder(self, holder.break_after)
        engine.render_frame(holder.last, depsgraph)

    monkeypatch.setattr(engine.ManylightsRenderEngine, "render", render)
    return holder


def test03_cancel_after_first_tile_ends_cleanly(scene, tmp_path, recorder):
    """Esc once the first tile is in: no tile is added after it (the one in flight stops at
    its next ray batch), the result is ended, and the EXR holds exactly that tile."""
    tiled_scene(scene, 512, 256, lights=48)  # 32 tiles of 64 × 64, ~200k shadow rays each
    recorder.break_after = 1
    br.set_multilayer_output(scene, tmp_path / "cancel.exr")
    bpy.ops.render.render(write_still=True)
    rec = recorder.last
    assert engine.LAST_STATS.get("cancelled") is True, engine.LAST_STATS
    total, done = 32, len(rec.progress)
    assert rec.breaks, "test_break never saw a finished tile"
    assert done == rec.breaks[0] == 1, f"{done - rec.breaks[0]} tiles were written after Esc"
    assert done < total
    assert rec.stats[-1].endswith("| cancelled"), rec.stats[-1]
    passes, names = read_exr_passes(tmp_path / "cancel.exr")
    assert_every_pass(passes, names)
    lit = int((passes["Direct"].max(axis=-1) > 0).sum())
    assert lit == done * 64 * 64, f"{lit} lit pixels for {done} finished tiles"


def legacy_blender_setup(binary, extension_zip, tmp_path):
    """For a real Blender binary (Debian's 3.4): the add-on laid out as a legacy add-on with its
    wheels, a sandboxed user config, and the Cornell box made by that Blender (3.4 cannot read a
    5.0 .blend). Returns (environment for the binary, folder of the scene)."""
    scripts, config, scenes = tmp_path / "scripts", tmp_path / "config", tmp_path / "scenes"
    config.mkdir()
    package.install_legacy(extension_zip, scripts)
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(scripts), BLENDER_USER_CONFIG=str(config))
    env.pop("PYTHONPATH", None)  # the binary's own Python must not see the repository or venv
    made = subprocess.run([binary, "-b", "--factory-startup", "--python",
                           str(ROOT / "blend_scenes" / "make_scenes.py"), "--", "--out", str(scenes),
                           "cornell_box.blend"], env=env, capture_output=True, text=True, timeout=120)
    assert made.returncode == 0 and (scenes / "cornell_box.blend").exists(), made.stdout[-2000:]
    return env, scenes


def test04_blender_binary_renders_headless(extension_zip, tmp_path):
    """`blender -b scene.blend -E MANYLIGHTS -o //out_ -F OPEN_EXR_MULTILAYER -f 1` on a real
    Blender binary (Debian's 3.4 here: a legacy add-on, its wheels unpacked beside it), with
    the Cornell box made by that Blender from blend_scenes/make_scenes.py; the image matches
    the bpy 5.0 module's render of blend_scenes/cornell_box.blend."""
    binary = shutil.which("blender")
    if binary is None:
        pytest.skip("no blender binary on PATH: `python3 build.py test` installs Debian's "
                    "(apt-get install -y --no-install-recommends blender) when run as root")
    env, scenes = legacy_blender_setup(binary, extension_zip, tmp_path)
    # 25 % resolution (64×64) and the deterministic exhaustive method keep the two renders quick
    # and comparable; the command is otherwise the README's.
    small = ("import bpy; bpy.context.scene.render.resolution_percentage = 25; "
             "bpy.context.scene.manyl.method = 'EXHAUSTIVE'; bpy.context.scene.manyl.indirect = False")
    cmd = [binary, "-b", str(scenes / "cornell_box.blend"), "--addons", "manylights", "--python-expr", small,
           "-E", "MANYLIGHTS", "-o", "//out_", "-F", "OPEN_EXR_MULTILAYER", "-f", "1"]
    t0 = time.perf_counter()
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    log = run.stdout + run.stderr
    assert run.returncode == 0, log[-3000:]
    assert "Many Lights | method exhaustive" in log and "Error" not in log, log[-3000:]
    assert not list(scenes.glob("*.crash.txt")) and not list(tmp_path.glob("*.crash.txt"))
    print(f"{' '.join(cmd)}  ({time.perf_counter() - t0:.1f} s)\n{log[-1500:]}")
    theirs, names = read_exr_passes(scenes / "out_0001.exr")
    assert_every_pass(theirs, names)

    # The same scene through the bpy 5.0 module, in this process.
    br.ensure_registered()
    bpy.ops.wm.open_mainfile(filepath=str(CORNELL))
    scene = bpy.context.scene
    scene.render.engine = "MANYLIGHTS"
    scene.render.resolution_percentage = 25
    scene.manyl.method = "EXHAUSTIVE"
    scene.manyl.indirect = False
    br.set_multilayer_output(scene, tmp_path / "ours.exr")
    bpy.ops.render.render(write_still=True)
    ours, _ = read_exr_passes(tmp_path / "ours.exr")
    assert theirs["Combined"].shape == ours["Combined"].shape == (64, 64, 4)
    for name in engine.PASSES:  # the same up to float rounding (3.4 and 5.0 round the meshes alike, but
        a, b = theirs[name], ours[name]  # not their light transforms: measured ≤ 1e-4 relative)
        scale = max(1.0, float(np.abs(b).max()))
        assert np.abs(a - b).max() <= 1e-3 * scale, f"pass {name}: Blender 3.4 and 5.0 differ by {np.abs(a - b).max()}"
        assert np.sqrt(np.mean((a - b) ** 2)) <= 1e-5 * scale, f"pass {name}: RMS difference"


def test04b_blender_binary_renders_an_animation(extension_zip, tmp_path):
    """`blender -b scene.blend -E MANYLIGHTS -s 1 -e 3 -a`, the command a render farm runs, on
    Debian's 3.4 binary: a camera track over three frames renders every frame, and frames 2
    and 3 reuse the point lights and light trees of frame 1 (the status line says so)."""
    binary = shutil.which("blender")
    if binary is None:
        pytest.skip("no blender binary on PATH (see test04)")
    env, scenes = legacy_blender_setup(binary, extension_zip, tmp_path)
    track = ("import bpy; s = bpy.context.scene; s.render.resolution_percentage = 12; "
             "s.manyl.method = 'LIGHTCUTS'; s.manyl.indirect = False; c = s.camera\n"
             "for f in (1, 2, 3):\n    c.location.x = 0.05 * (f - 2); c.keyframe_insert('location', frame=f)")
    cmd = [binary, "-b", str(scenes / "cornell_box.blend"), "--addons", "manylights", "--python-expr", track,
           "-E", "MANYLIGHTS", "-o", "//anim_####", "-F", "OPEN_EXR_MULTILAYER", "-s", "1", "-e", "3", "-a"]
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    log = run.stdout + run.stderr
    assert run.returncode == 0 and "Error" not in log, log[-3000:]
    frames = [scenes / f"anim_{f:04d}.exr" for f in (1, 2, 3)]
    assert all(f.exists() for f in frames), log[-3000:]
    finals = re.findall(r"Many Lights \| method lightcuts \|[^\n]*rays/pixel[^\n]*", log)
    assert len(finals) == 3 and "reused" not in finals[0], finals
    assert all("lights and trees reused" in line for line in finals[1:]), finals
    images = [read_exr_passes(f)[0]["Combined"] for f in frames]
    assert images[0].max() > 0 and not np.array_equal(images[0], images[2])


def test04c_blender_window_draws_the_viewport(extension_zip, tmp_path):
    """Rendered shading in a real Blender window (Debian's 3.4 under Xvfb, Mesa's software
    OpenGL): view_update / view_draw run, the gpu texture is drawn, the view converges through
    its stages, and the screenshot of the 3D view shows the Cornell box (light budget 2,000,
    direct light, to converge quickly in an 800×600 window)."""
    binary, xvfb = shutil.which("blender"), shutil.which("xvfb-run")
    if binary is None or xvfb is None:
        pytest.skip("needs a blender binary and xvfb-run (apt-get install blender xvfb xauth libgl1-mesa-dri)")
    env, scenes = legacy_blender_setup(binary, extension_zip, tmp_path)
    quick = ("import bpy; m = bpy.context.scene.manyl; m.light_budget = 2000; m.indirect = False; "
             "m.method = 'LIGHTCUTS'")
    png, report = tmp_path / "view.png", tmp_path / "view.json"
    cmd = [xvfb, "-a", "-s", "-screen 0 800x600x24", binary, "--factory-startup",
           str(scenes / "cornell_box.blend"), "--addons", "manylights", "--python-expr", quick,
           "--python", str(HERE / "viewport_xvfb.py"), "--", str(png), str(report), "240"]
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=400)
    log = run.stdout + run.stderr
    assert report.exists(), log[-3000:]
    state = json.loads(report.read_text())
    print(json.dumps(state))
    assert "error" not in state and "Traceback" not in log, (state, log[-3000:])
    assert state["converged"] is not None and set(state["stages"]) == {"1", "2", "3"}, state
    assert state["last"]["view"][0] > 100 and list(state["last"]["size"]) == state["last"]["view"][::-1]
    shot = bpy.data.images.load(str(png))
    w, h = shot.size
    pixels = np.empty(w * h * 4, np.float32)
    shot.pixels.foreach_get(pixels)
    centre = pixels.reshape(h, w, 4)[h // 4:3 * h // 4, w // 4:3 * w // 4, :3]
    bpy.data.images.remove(shot)
    assert centre.mean() > 0.05 and (centre.max(axis=-1) - centre.min(axis=-1)).max() > 0.2  # lit, coloured walls


KEY_PANELS = ("DATA_PT_context_light", "DATA_PT_EEVEE_light", "DATA_PT_spot",
              "EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface",
              "WORLD_PT_context_world", "EEVEE_WORLD_PT_surface", "DATA_PT_context_camera",
              "DATA_PT_lens", "DATA_PT_camera", "RENDER_PT_format", "RENDER_PT_frame_range",
              "RENDER_PT_output", "RENDER_PT_color_management")


def test05_stock_panels_show_for_the_engine(scene):
    for name in KEY_PANELS:
        assert "MANYLIGHTS" in getattr(bpy.types, name).COMPAT_ENGINES, name
    assert engine.ManylightsRenderEngine.bl_use_shading_nodes_custom is False
    addon.unregister()
    try:
        for name in KEY_PANELS:
            assert "MANYLIGHTS" not in getattr(bpy.types, name).COMPAT_ENGINES, name
        assert not hasattr(bpy.types.Scene, "manyl")
    finally:
        addon.register()


def test06_passes_on_the_render_layers_node(scene):
    scene.render.engine = "MANYLIGHTS"
    tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
    scene.compositing_node_group = tree
    node = tree.nodes.new("CompositorNodeRLayers")
    node.scene = scene
    enabled = {o.name for o in node.outputs if o.enabled}
    expected = {"Image", "Alpha"} | (set(engine.PASSES) - {"Combined"})
    assert expected <= enabled, f"missing sockets {sorted(expected - enabled)}"


def test07_progress_lines_and_tile_updates(scene, recorder):
    tiled_scene(scene, 128, 64)  # 2 tiles
    scene.manyl.edge_spp = 0   # one ray a pixel: the centres alone
    bpy.ops.render.render()
    rec = recorder.last
    assert rec.progress == [0.5, 1.0]
    tile_lines = [line for line in rec.stats if "tile" in line]
    assert len(tile_lines) == 2, rec.stats
    assert re.fullmatch(r"Many Lights \| method exhaustive \| tile 2/2 \| [\d,]+ rays", tile_lines[-1]), tile_lines
    rays = int(tile_lines[-1].split("|")[-1].split()[0].replace(",", ""))
    assert rays == engine.LAST_STATS["shadow_rays"] == 128 * 64
    assert rec.stats[-1].startswith("Many Lights | method exhaustive | 1 lights | 8,192 rays"), rec.stats[-1]
    assert rec.results >= 1  # the last tile at least (earlier ones when the write is cheap)


def test08_unsupported_features_warn_once_each(scene, recorder):
    tiled_scene(scene, 128, 64)
    mat = bpy.data.materials.new("Glassy")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf, out = nodes["Principled BSDF"], nodes["Material Output"]
    bsdf.inputs["Transmission Weight"].default_value = 0.5
    bsdf.inputs["Alpha"].default_value = 0.5
    links.new(nodes.new("ShaderNodeTexImage").outputs["Color"], bsdf.inputs["Base Color"])
    links.new(nodes.new("ShaderNodeVolumePrincipled").outputs["Volume"], out.inputs["Volume"])
    bpy.data.objects["Ground"].data.materials[0] = mat
    wnodes = scene.world.node_tree.nodes
    scene.world.node_tree.links.new(wnodes.new("ShaderNodeVolumeScatter").outputs["Volume"],
                                    wnodes["World Output"].inputs["Volume"])
    scene.camera.data.dof.use_dof = True
    hair = bpy.data.objects.new("Hair", bpy.data.hair_curves.new("Hair"))
    scene.collection.objects.link(hair)
    bpy.ops.render.render()
    assert "error" not in engine.LAST_STATS, engine.LAST_STATS
    messages = [m for kind, m in recorder.last.reports if kind == {"WARNING"}]
    expected = ["material 'Glassy': rough transmission (roughness 0.5) is rendered as smooth glass",
                "material 'Glassy': transparency (Alpha below 1)",
                "material 'Glassy': node 'Image Texture' (Image Texture without an image) is not "
                "supported: input 'Base Color' of 'Principled BSDF' uses its default value",
                "material 'Glassy': its volume shader is not supported",
                "world 'World': its volume shader is not supported",
                "camera 'Camera': depth of field is not supported",
                "object 'Hair': hair curves are not supported"]
    for text in expected:
        hits = [m for m in messages if text in m]
        assert len(hits) == 1, f"{text!r} reported {len(hits)} times in {messages}"
    assert len(messages) == len(set(messages))
