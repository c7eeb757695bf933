"""Instant radiosity (Keller 1997, "Instant Radiosity", SIGGRAPH '97): light paths traced from
the emitters, a virtual point light (VPL) left at every hit, glossy and metal ones included.

Paths start from the direct point lights themselves (lights.py has already turned every
emitter into them): a light is chosen by power, stratified; an omni light emits uniformly
over the sphere, an oriented light cosine-weighted about its normal, both weighted by their
cone profile; a directional light sends its ray from a disc of the scene's bounding radius R
perpendicular to it, carrying E·πR². Rays are traced bounce by bounce in numpy batches with
embreex (tracer.py). At a hit carrying flux Φ that arrived from direction ω_in:

- the VPL (the core's `vpl_lights`): on a glossy or metal material a *BSDF VPL* that keeps ω_in
  and its material and emits Φ·f(ω_in, ω)·cosθ towards ω (shading.h, vpl_emission); on a purely
  diffuse one a cosine emitter of intensity Φ·ρ/π. Both follow the kernel's BSDF (make_bsdf).
- the path continues by sampling the whole BSDF (the core's `sample_bsdf`, bsdf_sampling.h:
  diffuse and specular lobes, metals included) with weight f·cos/pdf, and Russian roulette
  with survival min(1, max weight) — the albedo in expectation — until `settings.bounces` VPL
  generations.

A VPL is a point: close to a receiver its cos/d² is bounded by the clamp (ShadingOptions),
whose default is derived from the VPLs' footprint (vpl_clamp): the area each VPL stands for,
A = (area of the surfaces the paths hit) / VPLs, so their spacing is s = √A. Closer than a
few spacings a receiver sees the VPLs as points rather than as the smooth light they sample:
the point sum of a jittered lattice of spacing s varies by 13 % at distance s, 3.6 % at 2s,
1.7 % at 3s (measured), so the default caps cos/d² at its value at 3s, 1/(9A). It scales as
1/length², like cos/d², so it does not depend on the scene's scale, and it loosens as the VPLs
get denser (the bias vanishes with their number). The energy it removes is in the render
statistics. Measured on the glossy Cornell box (README): relative RMSE against Cycles 10.9 %
with the disc's 1/a² = π/A, 7.4 % at 1/(4A), 5.8 % at 1/(9A) (before the Principled BSDF was
merged; after it, 5.0 % at 1/(9A), 10.7 % with the clamp off).
"""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import _core
from .light_arrays import (DIRECTIONAL, OMNI, ORIENTED, LightArrays, cone_power_factor, cone_profile,
                           luminance, spread_profile)
from .sampling import (concentric_disk, cosine_hemisphere, orthonormal_frames, sphere_directions,
                       stratified_2d, stratified_choice)
from .materials import core_materials, has_glossy_lobe, make_materials, material_rows, textured_rows
from .scene import Scene
from .settings import RenderSettings
from .textures import shade_points

BATCH_PATHS = 1 << 18
# Paths one thread traces at a time: a batch is cut into about CHUNKS_PER_BATCH chunks of
# CHUNK_PATHS … MAX_CHUNK_PATHS paths (numpy's per-call cost, which holds the GIL, dominates
# small chunks). The cut depends on the batch alone, never on the thread count.
CHUNK_PATHS = 1 << 10
MAX_CHUNK_PATHS = 1 << 14
CHUNKS_PER_BATCH = 8

MAX_PATHS_PER_VPL = 50     # give up when paths keep missing the geometry
FAR = 1e30


def chunk_paths(n: int) -> int:
    """Paths per chunk of a batch of n paths."""
    return int(min(max(CHUNK_PATHS, -(-n // CHUNKS_PER_BATCH)), MAX_CHUNK_PATHS))


def reflects(scene: Scene) -> np.ndarray:
    """Per material: can it reflect light at all (a diffuse base or a glossy lobe)?"""
    return np.array([max(m.base_color) > 0 or has_glossy_lobe(m) for m in scene.materials], bool)


def diffuse_albedo(scene: Scene) -> np.ndarray:
    """Per-material RGB Lambert albedo as the kernel weights the diffuse base (shading.h
    diffuse_albedo: base·(1 − metallic) under the specular layer, averaged over views)."""
    return np.clip(_core.diffuse_albedo(make_materials(scene)).astype(np.float64), 0.0, 1.0)


class PathSource:
    """Samples the first ray of light paths from a set of point lights."""

    def __init__(self, lights: LightArrays, scene: Scene):
        lo = scene.vertices.min(axis=0).astype(np.float64)
        hi = scene.vertices.max(axis=0).astype(np.float64)
        self.center = 0.5 * (lo + hi)
        self.radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-6)
        self.lights = lights
        power = lights.power().astype(np.float64)
        power[lights.kind == DIRECTIONAL] *= np.pi * self.radius ** 2
        self.power = power
        self.weight = luminance(power)
        self.total = float(self.weight.sum())
        self.factor = cone_power_factor(lights.kind, lights.cone_cos, lights.cone_smooth)

    def sample(self, n: int, rng: np.random.Generator):
        """(origins, directions, tmax, flux per path for one path in all, s² of each path's
        soft-falloff disc — 0 but for omni lights with Soft Falloff, lights.py) for n paths, in
        a random order (so that any prefix of them is an unbiased subset)."""
        pick, _ = stratified_choice(self.weight, n, rng)
        # Each set is stratified on its own; shuffled against each other so that a light's
        # place in the CDF (and with it, its position) does not steer its direction.
        uv = stratified_2d(n, rng)[rng.permutation(n)]
        order = rng.permutation(n)
        pick, uv = pick[order], uv[order]
        L = self.lights
        kind = L.kind[pick]
        pos = L.position[pick].astype(np.float64)
        axis = L.direction[pick].astype(np.float64)
        dirs = np.empty((n, 3))
        origins = pos.copy()
        tmax = np.full(n, FAR)
        omni, oriented, directional = kind == OMNI, kind == ORIENTED, kind == DIRECTIONAL
        dirs[omni] = sphere_directions(uv[omni])
        dirs[oriented] = cosine_hemisphere(axis[oriented], uv[oriented])
        if oriented.any():
            # An oriented light's own magnitude is its error (rays.h); VPLs and emissive
            # samples already sit off their surfaces.
            origins[oriented] = _core.offset_origins(pos[oriented].astype(np.float32),
                                                     axis[oriented].astype(np.float32),
                                                     np.zeros(int(oriented.sum()), np.float32))
        if directional.any():
            origins[directional], dirs[directional], tmax[directional] = self._disc_rays(
                axis[directional], uv[directional])
        cos_axis = np.sum(dirs * axis, axis=1)
        profile = np.where(directional, 1.0, cone_profile(cos_axis, L.cone_cos[pick], L.cone_smooth[pick])
                           * spread_profile(cos_axis, L.spread[pick]))
        scale = self.total / self.weight[pick] * profile / self.factor[pick]
        flux = self.power[pick] * scale[:, None]
        soft2 = np.where(omni, L.footprint[pick].astype(np.float64) / np.pi, 0.0)
        return origins, dirs, tmax, flux, soft2

    def _disc_rays(self, towards: np.ndarray, uv: np.ndarray):
        """Rays along −towards from a disc of radius R in front of the scene's bounding sphere."""
        d = concentric_disk(uv) * self.radius
        t, s = orthonormal_frames(towards)
        origins = self.center + 2 * self.radius * towards + d[:, :1] * t + d[:, 1:] * s
        return origins, -towards, np.full(len(towards), 4 * self.radius)


def hit_frame(scene: Scene, hits: dict, origins, dirs):
    """(mask of hits, positions, unit normals facing the arriving ray, material, rounding-error
    magnitudes of the positions) of a batch."""
    prim = np.asarray(hits["primID"])
    hit = prim >= 0
    tri = prim[hit]
    u, v = np.asarray(hits["u"])[hit], np.asarray(hits["v"])[hit]
    p, ng = scene.surface_points(tri, u, v)
    ng = np.where((np.sum(ng * dirs[hit], axis=1) > 0)[:, None], -ng, ng)
    return hit, p, ng, scene.tri_material[tri], scene.surface_error(tri, u, v)


class MaterialTable:
    """The render's material rows (materials.material_rows) and the textured hits' own rows
    appended as paths find them (a BSDF VPL on a textured surface keeps its hit's row)."""

    def __init__(self, scene: Scene):
        self.rows = material_rows(scene)
        self.base = len(self.rows)
        self.core = core_materials(self.rows)
        self.lock = threading.Lock()   # chunks of paths are traced on several threads

    def at_hits(self, scene: Scene, tri, u, v, normal, material):
        """(core Materials, material index per hit): textured hits get rows of their own,
        appended under the lock (their order may vary with the threads, each index its row)."""
        textured, texel, _, _ = shade_points(scene, tri, u, v, normal)
        if not textured.any():
            return self.core, material
        with self.lock:
            self.rows, material = textured_rows(self.rows, material, textured, texel)
            self.core = core = core_materials(self.rows)
        return core, material


def trace_paths(scene, source, tracer, settings, materials, n, rng):
    """Trace n paths; returns a dict of their VPLs (path index, position, normal, intensity,
    material, incoming, emission_max, triangle), intensities for a flux normalised to one path
    in all. `materials` is a MaterialTable (it grows by the textured hits' rows)."""
    origins, dirs, tmax, flux, soft2 = source.sample(n, rng)
    path = np.arange(n)
    out = []
    for bounce in range(settings.bounces):
        if not len(path):
            break
        hits = tracer.intersect(origins, dirs, tmax)
        hit, p, normal, mat, error = hit_frame(scene, hits, origins, dirs)
        path, flux, incoming = path[hit], flux[hit], -dirs[hit]
        if bounce == 0 and np.any(soft2 > 0):
            # A soft-falloff light lights a surface at distance t by t²/(t² + s²) of the point's
            # irradiance (shading.cpp, evaluate_light): so does the path's first hit.
            t2 = np.sum((p - origins[hit]) ** 2, axis=1)
            flux = flux * (t2 / (t2 + soft2[hit]))[:, None]
        tri = np.asarray(hits["primID"])[hit]
        table, mat = materials.at_hits(scene, tri, np.asarray(hits["u"])[hit], np.asarray(hits["v"])[hit],
                                       normal, mat)
        # The VPL sits just off its surface on the lit side (the kernel's ray offset, rays.h):
        # a shadow ray ending exactly on the surface would hit it at grazing angles.
        p = _core.offset_origins(p.astype(np.float32), normal.astype(np.float32), error).astype(np.float64)
        n32, in32 = normal.astype(np.float32), incoming.astype(np.float32)
        mat32 = np.ascontiguousarray(mat, np.int32)
        intensity, vpl_material, emission = _core.vpl_lights(table, mat32, n32, in32, flux.astype(np.float32))
        keep = intensity.max(axis=1) > 0
        out.append(dict(path=path[keep], position=p[keep], normal=normal[keep], intensity=intensity[keep],
                        material=vpl_material[keep], incoming=incoming[keep], emission_max=emission[keep],
                        triangle=tri[keep]))
        if bounce + 1 == settings.bounces:
            break
        # Sample the whole BSDF, then Russian roulette on the sample's weight f·cos/pdf.
        wi, weight = _core.sample_bsdf(table, mat32, n32, in32, rng.random((len(path), 3)).astype(np.float32))
        weight = weight.astype(np.float64)
        q = np.minimum(weight.max(axis=1), 1.0)
        live = rng.random(len(q)) < q
        path, p = path[live], p[live]
        flux = flux[live] * (weight[live] / q[live, None])
        dirs = wi[live].astype(np.float64)
        origins = p
        tmax = np.full(len(path), FAR)
    if not out:
        return {k: np.zeros((0, 3)) if k in ("position", "normal", "intensity", "incoming") else np.zeros(0, np.int64)
                for k in ("path", "position", "normal", "intensity", "material", "incoming", "emission_max", "triangle")}
    return {k: np.concatenate([o[k] for o in out]) for k in out[0]}


def vpl_footprint(scene: Scene, triangles: np.ndarray, count: int) -> float:
    """The area one VPL stands for: the area of the triangles the paths hit, over the VPLs."""
    hit = np.unique(triangles)
    c = scene.vertices[scene.triangles[hit]].astype(np.float64)
    area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1).sum()
    return float(area / max(count, 1))


CLAMP_SPACINGS = 3.0   # the default clamp is cos/d² at this many VPL spacings (module doc)


def vpl_clamp(footprint: float) -> float:
    """The default clamp of VPLs of `footprint` area (module doc): 1/(3√A)²."""
    return float(1.0 / (CLAMP_SPACINGS ** 2 * footprint)) if footprint > 0 else 0.0


def trace_batch(scene, source, tracer, settings, materials, n, rng, pool, needed, threads):
    """trace_paths for up to n paths, as chunks (chunk_paths) traced on `pool`'s `threads`
    threads, until the chunks so far hold `needed` VPLs. Each chunk draws from its own
    generator, seeded in order from `rng`, and the chunks are taken in order (at most one per
    thread ahead of the one awaited), so the VPLs do not depend on the number of threads; a
    prefix of the joined paths is still an unbiased subset (each chunk is a shuffled, stratified
    set of its own). Returns (VPLs, paths they came from). Embree and the core's calls release
    the GIL but are ~6 % of this stage; the numpy around them mostly holds it (README)."""
    chunk = chunk_paths(n)
    sizes = [min(chunk, n - start) for start in range(0, n, chunk)]
    seeds = rng.integers(0, 1 << 63, size=len(sizes))
    ahead = max(1, threads)
    submit = lambda i: pool.submit(trace_paths, scene, source, tracer, settings, materials, sizes[i],
                                   np.random.default_rng(int(seeds[i])))
    futures = [submit(i) for i in range(min(ahead, len(sizes)))]
    chunks, traced, count = [], 0, 0
    for i in range(len(sizes)):
        chunk = futures[i].result()
        if i + ahead < len(sizes):
            futures.append(submit(i + ahead))
        chunk["path"] = chunk["path"] + traced
        chunks.append(chunk)
        traced += sizes[i]
        count += len(chunk["path"])
        if count >= needed:
            break
    for f in futures[len(chunks):]:
        f.cancel()
    for f in futures[len(chunks):]:
        if not f.cancelled():
            f.result()   # let a chunk already running finish before the next batch
    return {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}, traced


# Threads VPL tracing uses unless told: one. Measured on an idle machine (`python3 build.py
# bench vpl`, whose control, embreex alone, ran 1.61–1.94× faster on two threads), two threads
# traced at 0.83× (10k VPLs) and 0.89× (100k) of one: Embree and the core's calls are ~6 % of
# this stage, the numpy around them holds the GIL. The chunks still make the VPLs the same for
# any count, so a faster stage (its bookkeeping in C++) can turn threads on without changing
# an image.
TRACE_THREADS = 1


def trace_vpls(scene: Scene, lights: LightArrays, settings: RenderSettings, tracer,
               rng: np.random.Generator, threads: int | None = None) -> tuple[LightArrays, dict]:
    """`settings.vpls` VPLs (fewer when paths keep missing the scene) from light paths, traced
    on `threads` threads (TRACE_THREADS when None; the same VPLs for any count)."""
    threads = TRACE_THREADS if threads is None else max(1, int(threads))
    source = PathSource(lights, scene)
    materials = MaterialTable(scene)
    target = settings.vpls
    parts, paths, count, per_path = [], 0, 0, 1.0
    with ThreadPoolExecutor(max_workers=threads) as pool:
        while count < target and paths < MAX_PATHS_PER_VPL * target:
            n = int(min(BATCH_PATHS, max(64, np.ceil(1.05 * (target - count) / per_path))))
            batch, n = trace_batch(scene, source, tracer, settings, materials, n, rng, pool, target - count,
                                   threads)
            used = n
            if count + len(batch["path"]) > target:
                # Keep whole paths only: the first k of this batch (the order is random).
                per = np.bincount(batch["path"], minlength=n)
                used = int(np.searchsorted(np.cumsum(per), target - count, side="right"))
                keep = batch["path"] < used
                batch = {k: v[keep] for k, v in batch.items()}
            parts.append(batch)
            paths += used
            count += len(batch["path"])
            per_path = max(count / max(paths, 1), 1e-3)
    if paths == 0 or count == 0:
        return LightArrays(), {"paths": paths, "vpls": 0}
    v = {k: np.concatenate([b[k] for b in parts]) for k in parts[0]}
    vpls = LightArrays.make(v["position"], v["normal"], v["intensity"] / paths, ORIENTED, indirect=True,
                            material=v["material"], incoming=v["incoming"], emission_max=v["emission_max"])
    if len(materials.rows) > materials.base:  # BSDF VPLs on textured surfaces name these rows
        vpls.material_rows = materials.rows
    footprint = vpl_footprint(scene, v["triangle"], len(vpls))
    info = {"paths": paths, "vpls": len(vpls), "bounces": settings.bounces,
            "bsdf_vpls": int(np.sum(vpls.material >= 0)), "footprint": footprint,
            "default_clamp": vpl_clamp(footprint),
            "power": [float(x) for x in vpls.power().sum(axis=0)]}
    return vpls, info


def add_vpls(scene: Scene, settings: RenderSettings, lights: LightArrays, stats, tracer=None) -> LightArrays:
    """`lights` plus their VPLs when indirect light is on and can exist (else says why in
    stats.skipped)."""
    reason = None
    if not settings.indirect:
        reason = "indirect light is off"
    elif len(scene.triangles) == 0:
        reason = "the scene has no geometry"
    elif len(lights) == 0:
        reason = "the scene has no lights"
    elif settings.vpls == 0 or settings.bounces == 0:
        reason = "vpls or bounces is 0"
    elif not reflects(scene)[np.unique(scene.tri_material)].any():
        reason = "no material reflects light"
    if reason:
        stats.skipped.append(f"vpl: {reason}")
        return lights
    if tracer is None:
        from .tracer import Tracer
        tracer = Tracer(scene.vertices, scene.triangles)
    rng = np.random.default_rng([settings.seed, 1 << 20])
    vpls, info = trace_vpls(scene, lights, settings, tracer, rng)
    stats.vpl = info
    if len(vpls) < settings.vpls:
        stats.notes.append(f"vpl: {len(vpls)} of {settings.vpls} VPLs (paths kept missing the scene)")
    out = LightArrays.concat([lights, vpls])
    if hasattr(vpls, "material_rows"):
        out.material_rows = vpls.material_rows
    return out
