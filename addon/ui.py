"""The Render Properties panel, and the stock Blender panels this engine uses."""
import bpy

ENGINE = "MANYLIGHTS"

# Stock panels the user needs for lights, materials, world, camera and output
# (docs/BLENDER_NOTES.md: those compatible with BLENDER_RENDER, plus a few EEVEE ones).
_EXTRA_PANELS = {"EEVEE_MATERIAL_PT_context_material", "EEVEE_MATERIAL_PT_surface",
                 "EEVEE_WORLD_PT_surface", "DATA_PT_EEVEE_light"}


def _stock_panels():
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if engines is None:
            continue
        if "BLENDER_RENDER" in engines or panel.__name__ in _EXTRA_PANELS:
            yield panel


def add_engine_to_panels():
    for panel in _stock_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def remove_engine_from_panels():
    for panel in _stock_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)


class MANYL_PT_render(bpy.types.Panel):
    bl_idname = "MANYL_PT_render"
    bl_label = "Many Lights"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.manyl
        layout.prop(s, "method")
        col = layout.column(heading="Lightcuts")
        col.active = s.method in {"AUTO", "LIGHTCUTS", "MDLC"}
        col.prop(s, "threshold")
        col.prop(s, "error_rule")
        col.prop(s, "mdlc_error_rule")
        col.prop(s, "share_cut")
        col.prop(s, "max_cut")
        col = layout.column(heading="Row-Column")
        col.active = s.method == "MRCS"
        col.prop(s, "rows")
        col.prop(s, "columns")
        col = layout.column()
        col.prop(s, "light_budget")
        col.prop(s, "spp")
        sub = col.column()
        sub.active = s.spp == 1
        sub.prop(s, "edge_spp")
        sub.prop(s, "edge_contrast")
        sub.prop(s, "edge_budget")
        col.prop(s, "seed")


class MANYL_PT_indirect(bpy.types.Panel):
    bl_idname = "MANYL_PT_indirect"
    bl_label = "Indirect Light"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    bl_parent_id = "MANYL_PT_render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def draw_header(self, context):
        self.layout.prop(context.scene.manyl, "indirect", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        s = context.scene.manyl
        layout.active = s.indirect
        layout.prop(s, "vpls")
        layout.prop(s, "bounces", text="Bounces" if s.is_property_set("bounces") else "Bounces (Cycles)")
        layout.prop(s, "clamp", text="Clamp" if s.is_property_set("clamp") else "Clamp (auto)")


PANELS = (MANYL_PT_render, MANYL_PT_indirect)
