"""The Scene contract: validation on construction, clear errors, nothing silently lost."""
import numpy as np
import pytest

from manyl_core import Camera, Light, Material, Scene, SceneError


def quad():
    return [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2), (0, 2, 3)]


def test01_nan_triangles_dropped_and_counted():
    v, t = quad()
    v = v + [(np.nan, 0, 0)]
    t = t + [(0, 1, 4)]
    with pytest.warns(UserWarning, match="1 triangles with NaN/Inf"):
        s = Scene(v, t, Camera())
    assert len(s.triangles) == 2
    assert any("NaN" in w for w in s.warnings)


def test02_material_index_out_of_range_uses_default():
    v, t = quad()
    with pytest.warns(UserWarning, match="out of range"):
        s = Scene(v, t, Camera(), materials=[Material("a")], tri_material=[0, 7])
    assert list(s.tri_material) == [0, s.default_material]
    assert s.materials[s.default_material].name == "default"


def test03_negative_light_refused_with_its_name():
    v, t = quad()
    with pytest.raises(SceneError, match="light 'Minus'.*negative"):
        Scene(v, t, Camera(), lights=[Light("Minus", "POINT", np.eye(4), power=-5.0)])


def test04_non_finite_inputs_name_the_object():
    v, t = quad()
    with pytest.raises(SceneError, match="light 'Bad'"):
        Scene(v, t, Camera(), lights=[Light("Bad", "POINT", np.eye(4), power=np.inf)])
    with pytest.raises(SceneError, match="material 'm'"):
        Scene(v, t, Camera(), materials=[Material("m", base_color=(np.nan, 0, 0))], tri_material=[0, 0])
    bad_cam = np.eye(4)
    bad_cam[0, 3] = np.nan
    with pytest.raises(SceneError, match="camera"):
        Scene(v, t, Camera(matrix_world=bad_cam))
    with pytest.raises(SceneError, match="vertex index"):
        Scene(v, [(0, 1, 9)], Camera())


def test05_recentred_keeps_precision_far_from_origin():
    v, t = quad()
    far = np.asarray(v, np.float64) * 1e-3 + 1e5
    s = Scene(far, t, Camera())
    assert np.allclose(s.origin, 1e5)
    # float32 at 1e5 has a 0.0078 ULP; re-centred vertices keep the millimetre square exact.
    assert np.allclose(s.vertices.astype(np.float64) + s.origin, far, atol=1e-9, rtol=0)


def test06_core_arrays_refuse_bad_input():
    import manyl_core as mc
    z = np.zeros((1, 3), np.float32)
    with pytest.raises(ValueError, match="intensity\\[0\\] is not finite"):
        mc.PointLights(z, z, np.full((1, 3), np.nan, np.float32), np.zeros(1, np.int32),
                       np.zeros(1, np.float32), np.zeros(1, np.float32), np.zeros(1, np.uint8))
    with pytest.raises(ValueError, match="kind\\[0\\] = 5"):
        mc.PointLights(z, z, z, np.full(1, 5, np.int32), np.zeros(1, np.float32),
                       np.zeros(1, np.float32), np.zeros(1, np.uint8))
    g = mc.GatherPoints(z, z, z, z, np.array([3], np.int32))
    mats = mc.Materials(np.ones((1, 3), np.float32), np.zeros(1, np.float32), np.ones(1, np.float32),
                        np.full(1, 1.5, np.float32), np.zeros(1, np.float32), np.ones((1, 3), np.float32),
                        np.ones(1, np.float32))
    lights = mc.PointLights(z, z, z, np.zeros(1, np.int32), np.zeros(1, np.float32),
                            np.zeros(1, np.float32), np.zeros(1, np.uint8))
    with pytest.raises(ValueError, match="material\\[0\\] = 3 is out of range"):
        mc.Exhaustive(lights, g, mats, mc.ShadingOptions())


def test06b_every_method_gets_the_same_checks():
    """The checks live in the core's constructors, not in one method's binding: a non-unit
    direction of an oriented light is refused when the lights are made (so Exhaustive and Mrcs,
    whose evaluation relies on it, can no more get one than LightForest), and unphysical
    reflectances and out-of-range materials are refused by every method."""
    import manyl_core as mc
    z = np.zeros((1, 3), np.float32)
    up = np.array([[0, 0, 1]], np.float32)
    one = (np.zeros(1, np.float32), np.zeros(1, np.float32), np.zeros(1, np.uint8))
    with pytest.raises(ValueError, match=r"direction\[0\] has length 2"):
        mc.PointLights(z, 2 * up, up, np.ones(1, np.int32), *one)
    lights = mc.PointLights(z, up, up, np.ones(1, np.int32), *one)
    g = mc.GatherPoints(z + 1, up, up, up, np.zeros(1, np.int32))
    def mats(base):
        return mc.Materials(np.full((1, 3), base, np.float32), np.zeros(1, np.float32), np.ones(1, np.float32),
                            np.full(1, 1.5, np.float32), np.zeros(1, np.float32), np.ones((1, 3), np.float32),
                            np.ones(1, np.float32))
    forest = mc.LightForest(lights)
    methods = {"Exhaustive": lambda m, g: mc.Exhaustive(lights, g, m, mc.ShadingOptions()),
               "Mrcs": lambda m, g: mc._core.Mrcs(lights, g, m, mc.ShadingOptions(), np.zeros(1, np.uint32), 1, 0),
               "Lightcuts": lambda m, g: mc.Lightcuts(forest, g, m, mc.ShadingOptions()),
               "Mdlc": lambda m, g: mc.Mdlc(forest, g, m, mc.ShadingOptions(), np.zeros(1, np.int64),
                                            np.ones(1, np.float32))}
    far = mc.GatherPoints(z + 1, up, up, up, np.array([1], np.int32))
    for name, make in methods.items():
        make(mats(0.5), g)
        with pytest.raises(ValueError, match="base_color"):
            make(mats(-0.5), g)
        with pytest.raises(ValueError, match=r"material\[0\] = 1 is out of range"):
            make(mats(0.5), far)


def test07_material_parameters_are_clamped_with_a_warning():
    v, t = quad()
    with pytest.warns(UserWarning, match="material 'hot'.*clamped"):
        s = Scene(v, t, Camera(), materials=[Material("hot", base_color=(1.5, -0.2, 0.5), roughness=3.0)])
    m = s.materials[0]
    assert m.base_color == (1.5, 0.0, 0.5) and m.roughness == 1.0   # above 1 kept, as Cycles does
