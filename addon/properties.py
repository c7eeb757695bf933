"""The engine's settings on the scene (`scene.manyl`), as the Render Properties panel shows them.
Enum items carry explicit indices so saved .blend files survive renames."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

METHOD_ITEMS = [
    ("AUTO", "Auto", "Exhaustive below 1024 lights (exact, and as fast there), else lightcuts", 0),
    ("LIGHTCUTS", "Lightcuts", "Per-pixel cuts through a light tree, error below the threshold (Walter 2005)", 1),
    ("MDLC", "Multidimensional", "Lightcuts over gather samples × lights, for anti-aliasing (Walter 2006)", 2),
    ("MRCS", "Row-Column Sampling", "Sample pixel rows, cluster lights, render one column per cluster (Hašan 2007)", 3),
    ("EXHAUSTIVE", "Exhaustive", "Every light for every pixel: slow, exact for the light set (the reference)", 4),
]

ERROR_RULE_ITEMS = [
    ("PIXEL", "Pixel", "Refine until the pixel's estimated total error (√Σσ² of its clusters) is below the "
                       "threshold, then evaluate the cut with fresh lights: unbiased", 0),
    ("CLUSTER", "Cluster", "Walter 2005: refine until every cluster's error bound is below the threshold", 1),
]


class ManylightsSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", items=METHOD_ITEMS, default="AUTO",
                         description="How the many lights are gathered per pixel")
    threshold: FloatProperty(
        name="Error Threshold", default=2.0, min=0.0, max=50.0, soft_min=0.1, soft_max=10.0,
        subtype="PERCENTAGE", precision=2,
        description="Lightcuts refines a cut until its error (the pixel's, or every cluster's: Error "
                    "Rule) is below this fraction of the pixel's estimate. Lower is more accurate and slower; 2% is "
                    "below what the eye notices (Weber's law)")
    error_rule: EnumProperty(name="Error Rule", items=ERROR_RULE_ITEMS, default="CLUSTER",
                             description="Lightcuts: what the threshold bounds (every cluster's "
                                         "error, Walter 2005; or the pixel's total error)")
    mdlc_error_rule: EnumProperty(name="Mdlc Error Rule", items=ERROR_RULE_ITEMS, default="PIXEL",
                                  description="Multidimensional lightcuts: what the threshold bounds "
                                              "(the pixel rule's error falls with the samples per pixel; "
                                              "Walter 2006's per-pair rule grows with them)")
    share_cut: BoolProperty(name="Share Pixel Cut", default=False,
                            description="Lightcuts, pixel rule, several samples: a pixel's samples share one cut, "
                                        "chosen at its first sample and evaluated at each with its own draws")
    max_cut: IntProperty(
        name="Max Cut", default=1000, min=1, soft_max=10000,
        description="Largest number of clusters per pixel; bounds the cost of the hardest pixels")
    rows: IntProperty(
        name="Rows", default=300, min=1, soft_max=2000,
        description="MRCS: pixels sampled against every light. More rows find more structure; "
                    "each costs one shadow ray per light")
    columns: IntProperty(
        name="Columns", default=900, min=1, soft_max=10000,
        description="MRCS: light clusters, one full-image column render each. More columns are "
                    "less noisy; each costs one shadow ray per pixel")
    light_budget: IntProperty(
        name="Light Budget", default=10000, min=1, soft_max=1000000,
        description="Point lights that area lights, emissive meshes, suns and the world are turned "
                    "into, shared by power. More lights are smoother and cost more memory and tree time")
    indirect: BoolProperty(
        name="Indirect Light", default=True,
        description="Add indirect light (diffuse and glossy) as virtual point lights (instant "
                    "radiosity), as Cycles renders it. Costs VPL tracing and many more lights per pixel")
    vpls: IntProperty(
        name="VPLs", default=10000, min=0, soft_max=1000000,
        description="Light paths traced from the emitters; each diffuse hit becomes a virtual point "
                    "light. More VPLs are smoother and add lights to every pixel's cut")
    bounces: IntProperty(
        name="Bounces", default=4, min=0, max=16,
        description="Longest light path for indirect light; each bounce adds VPLs and tracing time. "
                    "Until set here, the scene's Cycles Diffuse bounces (Light Paths) are used")
    clamp: FloatProperty(
        name="Clamp", default=0.0, min=0.0, soft_max=1000.0,
        description="Upper bound on cos/distance² of VPLs, in 1/scene-unit². Removes bright "
                    "splotches near VPLs at the cost of some energy, reported in the statistics. "
                    "0 disables it. Until set here, it is derived from the VPLs' spacing (cos/d² at three "
                    "spacings), which does not depend on the scene's scale")
    spp: IntProperty(
        name="Samples", default=1, min=1, soft_max=64,
        description="Camera samples per pixel (anti-aliasing); each sample is shaded, so the time "
                    "grows in proportion")
    edge_spp: IntProperty(
        name="Edge Samples", default=9, min=0, max=1024, soft_max=64,
        description="Anti-aliasing where the image needs it (with Samples 1): a pixel whose value differs "
                    "from a neighbour's by more than the edge contrast gets this many camera samples "
                    "(4 for a weak edge, contrast within 2.5× the threshold), spread by the scene's pixel filter; every other pixel keeps its "
                    "centre sample. 0 or 1 = off")
    edge_contrast: FloatProperty(
        name="Edge Contrast", default=0.2, min=0.01, max=0.99,
        description="Edge samples: the contrast |a - b| / (a + b) between neighbouring pixels above which "
                    "a pixel gets them (0.2: one is 1.5× the other). Lower finds more edges and costs more")
    edge_budget: FloatProperty(
        name="Edge Budget", default=1.0, min=0.0, soft_max=8.0,
        description="Edge samples cost at most this many times the pixel centres' shading (each sample "
                    "counted at its pixel's cut size); over it the weaker edges get fewer samples. "
                    "0 = no limit. A render region or a render-farm band applies it to its own pixels")
    seed: IntProperty(name="Seed", default=0, min=0,
                      description="Seed of every random choice (representatives, rows, VPL paths); the same seed "
                                  "renders the same image")
