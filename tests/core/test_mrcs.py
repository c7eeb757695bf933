"""Matrix row-column sampling (Hašan 2007): the estimator, the clustering heuristics, and the
method against the exhaustive oracle. Scenes are the Cornell box with constructed lights
(tests/scenes.py stand_in_cornell_lights) at small sizes."""
from __future__ import annotations

import numpy as np
import pytest

from bench.bench_mrcs import shading_options
from scenes import stand_in_cornell_lights
from manyl_core import RenderSettings, _core
from manyl_core.gather import gather_points
from manyl_core.methods import REGISTRY, MethodContext
from manyl_core.render import Renderer, core_gather, drive, make_materials
from manyl_core.tracer import Tracer
from scenes import cornell_box
from stats import z_test


def render(scene, lights, visibility=None, **settings):
    return Renderer(scene, RenderSettings(**{"indirect": False, **settings}), visibility, extra_lights=lights).run()


def mrcs_client(scene, lights, visibility=None, **settings):
    """An Mrcs client driven to the end over the whole image, and the gather points it used;
    one image-wide clustering (the paper's, whose internals the tests read) unless told."""
    s = RenderSettings(indirect=False, method="mrcs", **{"mrcs_slices": 1, **settings})
    tracer = Tracer(scene.vertices, scene.triangles)
    buffer = gather_points(scene, tracer)
    buffer = buffer.subset(np.flatnonzero(buffer.hit))
    ctx = MethodContext(lights=lights, core_lights=lights.to_core(), materials=make_materials(scene),
                        options=shading_options(scene, s), settings=s, glossy=False,
                        image_size=(scene.camera.width, scene.camera.height))
    client = REGISTRY["mrcs"].client_for(ctx, buffer, core_gather(buffer))
    drive(client, visibility or tracer.visible)
    return client, buffer


def brute_force_cost(R, cluster_of):
    """Σ_C Σ_{i,j∈C} ‖ρi‖‖ρj‖ − ρi·ρj straight from the definition (O(n²))."""
    R = np.asarray(R, np.float64)
    norms = np.linalg.norm(R, axis=1)
    total = 0.0
    for c in np.unique(cluster_of[cluster_of >= 0]):
        m = np.flatnonzero(cluster_of == c)
        total += np.sum(np.outer(norms[m], norms[m]) - R[m] @ R[m].T)
    return total


def grouped_matrix(rng, groups=8, per_group=40, rows=64, noise=1e-3, zeros=5):
    """Columns in `groups` groups of nearly parallel columns (disjoint row supports, random
    positive scales, relative noise `noise`) plus `zeros` zero columns. The best clustering
    into `groups` clusters is the groups themselves (cost 0 at noise 0)."""
    base = np.zeros((groups, rows))
    width = rows // groups
    for g in range(groups):
        base[g, g * width:(g + 1) * width] = rng.uniform(0.5, 1.5, width)
    label = np.repeat(np.arange(groups), per_group)
    scale = rng.lognormal(0.0, 1.0, len(label))
    R = base[label] * scale[:, None] * (1 + noise * rng.random((len(label), rows)))
    R = np.vstack([R, np.zeros((zeros, rows))]).astype(np.float32)
    return R, np.concatenate([label, -np.ones(zeros, np.int64)]).astype(np.int32)


def same_partition(a, b) -> bool:
    """True when assignments a and b group the columns alike (labels may differ)."""
    pairs = set(zip(a.tolist(), b.tolist()))
    return len(pairs) == len(set(a.tolist())) == len(set(b.tolist()))


# --- 1. Every light its own cluster: the exhaustive sum -------------------------------------

def test01_columns_equal_lights_is_exhaustive():
    scene = cornell_box(24, 24, light=None)
    lights = stand_in_cornell_lights(scene, 64, 200, seed=1)
    ref = render(scene, lights, method="exhaustive")
    out = render(scene, lights, method="mrcs", rows=12, columns=len(lights), seed=3)
    stats = out.stats["mrcs"]
    assert stats["clusters"] == len(lights)
    assert stats["zero_columns"] > 0, "the rule 'zero columns rendered too' is not exercised"
    for name in ("Direct", "Indirect", "Combined"):
        scale = np.abs(ref.passes[name]).max()
        assert scale > 0
        assert np.abs(out.passes[name] - ref.passes[name]).max() <= 1e-5 * scale, name


def test01b_slices_with_columns_equal_lights_are_exhaustive():
    """mrcs_slices > 1 (methods.SlicedMrcs): each slice's rows, clustering and columns; with
    every light its own cluster in every slice the image is still the exhaustive one, and the
    statistics add up over the slices."""
    scene = cornell_box(24, 24, light=None)
    lights = stand_in_cornell_lights(scene, 64, 200, seed=1)
    ref = render(scene, lights, method="exhaustive")
    out = render(scene, lights, method="mrcs", rows=12, columns=len(lights), seed=3, mrcs_slices=4)
    stats = out.stats["mrcs"]
    assert stats["slices"] == 4 and stats["clusters"] == 4 * len(lights)
    assert stats["row_rays"] > 0 and stats["column_rays"] > 0
    for name in ("Direct", "Indirect", "Combined"):
        scale = np.abs(ref.passes[name]).max()
        assert np.abs(out.passes[name] - ref.passes[name]).max() <= 1e-5 * scale, name


# --- 2. The clustering objective and each heuristic ------------------------------------------

def test02_cost_matches_definition(rng):
    R = rng.random((30, 7)).astype(np.float32)
    R[[3, 11]] = 0.0
    assignment = rng.integers(0, 4, 30).astype(np.int32)
    assignment[[3, 11]] = -1
    assert _core.clustering_cost(R, assignment) == pytest.approx(brute_force_cost(R, assignment), rel=1e-9)
    # α_i = Σ_j cost({i, j}) over all columns.
    norms = np.linalg.norm(R.astype(np.float64), axis=1)
    alpha = np.sum(np.outer(norms, norms) - R.astype(np.float64) @ R.T.astype(np.float64), axis=1)
    np.testing.assert_allclose(_core.seed_weights(R), alpha, rtol=1e-9, atol=1e-12)


def test03_cornell_objective_below_random(rng):
    scene = cornell_box(48, 48, light=None)
    lights = stand_in_cornell_lights(scene, 1000, 2000, seed=2)
    client, _ = mrcs_client(scene, lights, rows=100, columns=100, seed=4)
    R, ours = client.reduced_matrix, client.cluster_of
    nonzero = np.linalg.norm(R, axis=1) > 0
    assert client.clusters + client.zero_clusters == 100 and np.all((ours >= 0) == nonzero)
    cost = _core.clustering_cost(R, ours)
    assert cost == pytest.approx(brute_force_cost(R, ours), rel=1e-6)
    random_costs = []
    for _ in range(5):
        labels = np.where(nonzero, rng.permutation(np.arange(nonzero.sum()) % 100)[
            np.cumsum(nonzero) - 1], -1).astype(np.int32)
        random_costs.append(_core.clustering_cost(R, labels))
    split_only = _core.clustering_cost(R, _core.cluster_columns(R, 100, 4, 0.0))
    sampling_only = _core.clustering_cost(R, _core.cluster_columns(R, 100, 4, 1.0))
    print(f"\nCornell box, {len(lights)} lights, 100 rows, 100 clusters: objective "
          f"MRCS (2/3 sampling + 1/3 splitting) {cost:.4e}, splitting only {split_only:.4e}, "
          f"sampling only {sampling_only:.4e}, random assignments {min(random_costs):.4e} (best of 5)")
    assert cost < min(random_costs)


@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test04_sampling_finds_pure_clusters(rng, noise):
    """With enough seeds every group gets one, and every column goes to a seed of its own
    group, so each cluster is pure and the cost is at most the best 8-clustering's."""
    R, groups = grouped_matrix(rng, noise=noise)
    best = _core.clustering_cost(R, groups)
    for seed in range(4):
        a = _core.cluster_by_sampling(R, 80, seed)
        assert np.all((a < 0) == (groups < 0))
        for c in np.unique(a[a >= 0]):
            assert len(np.unique(groups[a == c])) == 1, f"seed {seed}: cluster {c} mixes groups"
        assert len(np.unique(a[a >= 0])) <= 80
        assert _core.clustering_cost(R, a) <= best * (1 + 1e-9) + 1e-12


def test05_sampling_separates_nearly_parallel_columns(rng):
    """Groups only 1 − cos ≈ 1e-7 apart, with norms spread over a factor 1e4: the assignment's
    ‖ρi‖‖ρs‖ − ρi·ρs must keep its digits (float accumulation mixes the groups)."""
    rows, groups, per = 300, 6, 50
    direction = rng.uniform(0.5, 1.5, rows)
    tilt = np.zeros((groups, rows))
    for g in range(groups):
        tilt[g, rng.choice(rows, 3, replace=False)] = 1e-3
    label = np.repeat(np.arange(groups), per)
    R = ((direction + tilt[label] * direction) * np.exp(rng.uniform(0, 9, len(label)))[:, None]).astype(np.float32)
    for seed in range(4):
        a = _core.cluster_by_sampling(R, 60, seed)
        for c in np.unique(a):
            assert len(np.unique(label[a == c])) == 1, f"seed {seed}: cluster {c} mixes groups"


def test06_splitting_recovers_known_clustering(rng):
    R, groups = grouped_matrix(rng, noise=1e-3)
    best = _core.clustering_cost(R, groups)
    one = np.where(groups >= 0, 0, -1).astype(np.int32)
    assert _core.clustering_cost(R, one) > 1e3 * best
    for seed in range(4):
        a = _core.split_clusters(R, one, 8, seed)
        assert len(np.unique(a[a >= 0])) == 8
        assert same_partition(a, groups), f"seed {seed}: splitting did not find the groups"
        assert _core.clustering_cost(R, a) == pytest.approx(best, rel=1e-9)


def test07_combined_counts_and_zero_columns(rng):
    R, groups = grouped_matrix(rng, noise=1e-3)
    nonzero = groups >= 0
    a = _core.cluster_columns(R, 8, 0)
    assert np.all((a < 0) == ~nonzero) and len(np.unique(a[nonzero])) == 8
    singletons = _core.cluster_columns(R, 10_000, 0)
    assert np.all(singletons[~nonzero] == -1)
    assert len(np.unique(singletons[nonzero])) == nonzero.sum()
    with pytest.raises(ValueError, match="sampling_fraction"):
        _core.cluster_columns(R, 8, 0, 1.5)


# --- 3. Unbiased over seeds -------------------------------------------------------------------

def light_columns(scene, lights):
    """Every light's full column (gather points × lights × 3, direct and indirect alike), by the
    exhaustive method one light at a time."""
    tracer = Tracer(scene.vertices, scene.triangles)
    buffer = gather_points(scene, tracer)
    buffer = buffer.subset(np.flatnonzero(buffer.hit))
    gather, materials = core_gather(buffer), make_materials(scene)
    options = shading_options(scene, RenderSettings(indirect=False))
    columns = np.zeros((len(buffer), len(lights), 3))
    for j in range(len(lights)):
        one = _core.Exhaustive(lights.select(np.arange(len(lights)) == j).to_core(), gather, materials, options)
        drive(one, tracer.visible)
        columns[:, j] = np.asarray(one.direct) + np.asarray(one.indirect)
    return columns, buffer


def region_sums(values, buffer, width, block=4):
    """Sums of per-gather-point values (M×3) over block×block pixel regions."""
    py, px = np.divmod(buffer.pixel, width)
    out = np.zeros(((width // block) ** 2, 3))
    np.add.at(out, (py // block) * (width // block) + px // block, values)
    return out


def test08_unbiased_over_seeds():
    """32 seeded renders (rows, clustering and representatives all re-drawn): the mean of each
    pass's region sums matches exhaustive (z-test, tests/stats.py), and the same test sees a
    3 % bias in the same renders. Given each clustering, the estimator's exact expectation
    (Σ_C Σ_{k∈C} p_k·w_k·col_k = Σ_C Σ_{k∈C} col_k, per pass) is the exhaustive image, while
    the split that gives each pass the representative × its group's share of Σ‖ρ‖ is not."""
    scene = cornell_box(16, 16, light=None)
    lights = stand_in_cornell_lights(scene, 36, 120, seed=5)
    columns, buffer = light_columns(scene, lights)
    indirect = lights.indirect.astype(bool)
    truth = [columns[:, indirect == g].sum(1) for g in (False, True)]
    expected = np.stack([region_sums(t, buffer, 16) for t in truth])
    ours, literal_error = [], 0.0
    for seed in range(32):
        client, b = mrcs_client(scene, lights, rows=48, columns=16, seed=seed)
        assert np.array_equal(b.pixel, buffer.pixel)
        norms = np.linalg.norm(client.reduced_matrix.astype(np.float64), axis=1)
        rep, weight = client.representatives
        # Sparse lights are exact columns (weight 1, outside the clustering: mrcs.h).
        exact = np.zeros(len(lights), bool)
        exact[rep[(client.cluster_of[rep] < 0) & (weight == 1.0)]] = True
        # Unbiased only when every light that reaches a gather point reaches a row too, or is exact.
        assert np.all(columns[:, (norms == 0) & ~exact] == 0), "a light reached pixels but no row: biased"
        direct, indir = np.asarray(client.direct, np.float64), np.asarray(client.indirect, np.float64)
        # The rendered passes are the estimator recomputed from the exact columns.
        for g, rendered in ((False, direct), (True, indir)):
            recomputed = np.einsum("mjc,j->mc", columns[:, rep], weight * (indirect[rep] == g))
            np.testing.assert_allclose(rendered, recomputed, rtol=1e-4, atol=1e-9)
        ours.append(np.stack([region_sums(direct, buffer, 16), region_sums(indir, buffer, 16)]))
        # Exact expectations given this clustering: ours, and the group-share split.
        cluster = client.cluster_of
        for g in (False, True):
            exact_sum = columns[:, exact & (indirect == g)].sum(1)
            mine = exact_sum + sum(columns[:, (cluster == c) & (indirect == g)].sum(1) for c in range(client.clusters))
            np.testing.assert_allclose(mine, truth[g], rtol=1e-9, atol=1e-12)
            share = exact_sum + sum(norms[(cluster == c) & (indirect == g)].sum() / norms[cluster == c].sum()
                        * columns[:, cluster == c].sum(1) for c in range(client.clusters))
            literal_error = max(literal_error, np.abs(share - truth[g]).max() / np.abs(truth[g]).max())
    result = z_test(np.array(ours), expected)
    print(f"\nMRCS unbiased over 32 seeds: worst |z| {result['worst']:.2f} of {result['z'].size} "
          f"region sums, threshold {result['threshold']:.2f}; group-share split off by "
          f"{100 * literal_error:.1f} % of the peak")
    assert result["passed"]
    assert not z_test(1.03 * np.array(ours), expected)["passed"], "the z-test cannot see a 3 % bias"
    assert literal_error > 1e-3


# --- 4. Fake oracles and bad input ------------------------------------------------------------

def test09_fake_oracles():
    scene = cornell_box(16, 16, light=None)
    lights = stand_in_cornell_lights(scene, 30, 60, seed=6)

    def all_visible(o, d, t):
        return np.ones(len(o), np.uint8)

    def all_occluded(o, d, t):
        return np.zeros(len(o), np.uint8)

    ref = render(scene, lights, all_visible, method="exhaustive")
    out = render(scene, lights, all_visible, method="mrcs", rows=20, columns=len(lights))
    np.testing.assert_allclose(out.passes["Combined"], ref.passes["Combined"], rtol=1e-5, atol=1e-9)
    dark = render(scene, lights, all_occluded, method="mrcs", rows=20, columns=8)
    assert dark.stats["mrcs"]["zero_columns"] == len(lights)
    # No light reaches a row: every column goes to the kept zero columns, and stays dark.
    assert dark.stats["mrcs"]["clusters"] == 0 and dark.stats["mrcs"]["zero_clusters"] == 8
    assert np.all(dark.passes["Direct"] == 0) and np.all(dark.passes["Indirect"] == 0)


def test10_bad_input():
    scene = cornell_box(8, 8, light=None)
    lights = stand_in_cornell_lights(scene, 4, 4, seed=7)
    lowered = render(scene, lights, method="mrcs", rows=600, columns=4)  # more rows than points: lowered
    assert lowered.stats["mrcs"]["rows"] == lowered.stats["gather_points"] < 600
    buffer = gather_points(scene, Tracer(scene.vertices, scene.triangles))
    buffer = buffer.subset(np.flatnonzero(buffer.hit))
    args = (lights.to_core(), core_gather(buffer), make_materials(scene), _core.ShadingOptions())
    with pytest.raises(ValueError, match="only"):
        _core.Mrcs(*args, np.array([0, len(buffer)], np.uint32), 4, 0)
    with pytest.raises(ValueError, match="at least one row"):
        _core.Mrcs(*args, np.zeros(0, np.uint32), 4, 0)
    R = np.ones((3, 2), np.float32)
    with pytest.raises(ValueError, match="expected 3"):
        _core.clustering_cost(R, np.zeros(2, np.int32))
    R[1, 1] = np.nan
    with pytest.raises(ValueError, match=r"reduced\[1, 1\] is not finite"):
        _core.cluster_columns(R, 2, 0)


# --- 5. The automatic slicing (methods.choose_slices) and sparse exact columns ----------------

def test11_slices_follow_the_footprints():
    """choose_slices from reduced columns of known footprints: n equal values on n of M rows is
    φ = n/M exactly (the participation ratio), and S = ⌈K / (rows · φ_ε)⌉ for the dense lights
    of all but ε of the energy, capped by the rows' share of the gather points; sparse lights
    (few rows reach them unshadowed: exact columns) decide nothing."""
    from manyl_core import methods
    M, rows = 1000, 100
    reduced = np.zeros((40, M), np.float32)
    for j in range(40):   # 30 lights on 2 rows each, 10 on 500 rows each (0.5 on each)
        n = 2 if j < 30 else 500
        reduced[j, j * 7 % (M - n):j * 7 % (M - n) + n] = 1.0 if n == 2 else 0.5
    reach = np.full(40, M, np.uint32)
    phi, energy, sparse = methods.light_footprints(reduced, reach)
    np.testing.assert_allclose(phi, [0.002] * 30 + [0.5] * 10, rtol=1e-12)
    np.testing.assert_allclose(energy, [2.0] * 30 + [250.0] * 10)
    assert not sparse.any()
    # 60 of 2560 energy (2.3 % < ε = 3 %) in the 2-row lights: the 500-row ones decide, 1 slice.
    assert methods.choose_slices(phi, energy, sparse, rows, points=10 ** 6)[0] == 1
    energy[:30] = 100.0   # now 3000 of 5500: φ_ε = 0.002, S = ⌈16 / (100 · 0.002)⌉ = 80
    s, info = methods.choose_slices(phi, energy, sparse, rows, points=10 ** 6)
    assert s == 80 == info["wanted_slices"] and info["footprint_quantile"] == pytest.approx(0.002)
    s, info = methods.choose_slices(phi, energy, sparse, rows, points=3000)   # rows ≤ 1000 points: 10
    assert s == 10 and "capped at 10 slices" in info["reason"]
    _, _, sparse = methods.light_footprints(reduced, np.where(np.arange(40) < 30, 2, M).astype(np.uint32))
    assert sparse[:30].all() and methods.choose_slices(phi, energy, sparse, rows, points=10 ** 6)[0] == 1
    with pytest.raises(ValueError, match="mrcs_slices"):
        RenderSettings(mrcs_slices=-1)


def test12_cornell_box_keeps_one_clustering():
    """The Cornell box's lights as the engine makes them (area-light samples and one-bounce
    VPLs under the VPL clamp, bench/cornell_lights.py) each light much of the image: the
    default MRCS keeps the paper's one image-wide clustering — the same image as
    mrcs_slices = 1 — and says why in the statistics. (Unclamped wall lights, whose 1/d²
    spikes light a few pixels each, get slices: stand_in_cornell_lights at 100 rows, 7.)"""
    from cornell_lights import cornell_lights   # tests/bench, on the path since bench_mrcs
    lights = cornell_lights(cornell_box(48, 48, light="area"), 3000, 0, 100.0)
    scene = cornell_box(48, 48, light=None)
    auto = render(scene, lights, method="mrcs", columns=200, seed=1, clamp=100.0)
    one = render(scene, lights, method="mrcs", columns=200, seed=1, clamp=100.0, mrcs_slices=1)
    s = auto.stats["mrcs"]
    assert s["slices"] == 1 and s["slices_auto"]["wanted_slices"] == 1 and s["slices_auto"]["probe_rays"] > 0
    assert np.array_equal(auto.passes["Combined"], one.passes["Combined"])
    assert auto.stats["shadow_rays"] == one.stats["shadow_rays"] + s["slices_auto"]["probe_rays"]


@pytest.mark.slow
def test13_default_mrcs_keeps_local_lights():
    """Issue 13, target 5, on a small copy of its scene (tests/scenes.py local_lights at 96×72,
    4,096 point lights 0.3–3 m above the floor, direct light): one image-wide clustering from
    300 rows cannot tell apart lights that each light a few square metres (relative RMSE
    13.5–19 % over seeds 0–2); the default chooses slices from the probe (6 here) and stays
    within 5 % (2.3–2.8 %), mean relative error within 3 % and the image mean within 1 %."""
    from scenes import local_lights
    from stats import mean_relative_error, relative_rmse
    scene = local_lights(96, 72)
    s = dict(indirect=False, error_pixels=0)
    ref = mc_render(scene, method="exhaustive", **s).passes["Combined"]
    one = mc_render(scene, method="mrcs", mrcs_slices=1, **s)
    auto = mc_render(scene, method="mrcs", **s)
    assert auto.stats["mrcs"]["slices"] > 1 and one.stats["mrcs"]["slices"] == 1
    image = auto.passes["Combined"]
    seen = ref.sum(-1) > 0
    print(f"\nlocal lights 96×72: relative RMSE one clustering {relative_rmse(one.passes['Combined'], ref):.2%}, "
          f"{auto.stats['mrcs']['slices']} slices {relative_rmse(image, ref):.2%}")
    assert relative_rmse(one.passes["Combined"], ref) > 0.05
    assert relative_rmse(image, ref) < 0.05
    assert mean_relative_error(image[seen], ref[seen]) < 0.03
    assert abs(image.mean() / ref.mean() - 1) < 0.01


def mc_render(scene, **settings):
    from manyl_core import render as render_scene
    return render_scene(scene, RenderSettings(**settings))
