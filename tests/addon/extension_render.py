"""Run by test_integration.py in a subprocess whose BLENDER_USER_RESOURCES is a fresh folder:
install the extension zip into Blender's user repository, enable it, set every panel property,
render a blend_scenes scene with write_still to a multilayer EXR, print a JSON report.

    python extension_render.py ZIP SCENE.blend OUT.exr REPORT.json

manyl_core and embreex are importable only from the extension's own wheels here (the
test venv's copies are hidden), so the render proves the zip is complete.
"""
import importlib.machinery
import json
import os
import sys

USER = os.path.realpath(os.environ["BLENDER_USER_RESOURCES"])
FROM_ZIP = ("manyl_core", "embreex", "addon")


class OnlyFromExtension:
    """A meta-path finder: the packages above resolve only under the sandboxed user folder."""

    def find_spec(self, name, path=None, target=None):
        if path is not None or name.split(".")[0] not in FROM_ZIP:
            return None
        allowed = [p for p in sys.path if os.path.realpath(p or ".").startswith(USER)]
        spec = importlib.machinery.PathFinder.find_spec(name, allowed)
        if spec is None:
            raise ModuleNotFoundError(f"{name} is not among the extension's wheels "
                                      f"(searched {allowed})", name=name)
        return spec


sys.meta_path.insert(0, OnlyFromExtension())

import bpy  # noqa: E402


def main(zip_path, scene_path, exr_path, report_path):
    bpy.ops.wm.read_homefile(use_factory_startup=True, use_empty=True)
    result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                       enable_on_install=True)
    assert result == {"FINISHED"}, result
    import bl_ext.user_default.manylights as addon

    bpy.ops.wm.open_mainfile(filepath=scene_path)
    scene = bpy.context.scene
    scene.render.engine = "MANYLIGHTS"
    # Every panel property, each away from its default (methods: those this build has).
    values = dict(method="EXHAUSTIVE", threshold=5.0, error_rule="PIXEL", mdlc_error_rule="CLUSTER", share_cut=True, max_cut=500, rows=120, columns=240,
                  light_budget=2000, indirect=False, vpls=500, bounces=2, clamp=10.0, spp=2, edge_spp=4,
                  edge_contrast=0.25, edge_budget=2.0, seed=7)
    inherited = {p.identifier for p in bpy.types.PropertyGroup.bl_rna.properties}  # name, rna_type
    names = {p.identifier for p in scene.manyl.bl_rna.properties} - inherited
    assert names == set(values), f"panel properties {sorted(names)} vs set here {sorted(values)}"
    for key, value in values.items():
        setattr(scene.manyl, key, value)
    settings = addon.engine.render_settings(scene.manyl)
    scene.render.resolution_percentage = 25
    image = scene.render.image_settings
    image.media_type = "MULTI_LAYER_IMAGE"
    image.file_format = "OPEN_EXR_MULTILAYER"
    image.color_depth = "32"
    scene.render.filepath = exr_path
    scene.render.use_file_extension = False
    bpy.ops.render.render(write_still=True)

    import embreex
    import manyl_core

    report = {
        "module": addon.__name__,
        "files": {"manyl_core": manyl_core.__file__, "embreex": embreex.__file__,
                  "addon": addon.__file__},
        "user": USER,
        "passes": list(addon.engine.PASSES),
        "stats": addon.engine.LAST_STATS,
        "settings": settings.as_dict(),
        "values": values,
    }
    with open(report_path, "w") as f:
        json.dump(report, f, default=str)


if __name__ == "__main__":
    main(*sys.argv[1:5])
