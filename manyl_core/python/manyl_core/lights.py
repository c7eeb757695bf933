"""Light generation: every Blender emitter becomes point lights (docs/DESIGN.md, "light generation").

Conventions (docs/BLENDER_NOTES.md, each checked against Cycles): a POINT of power P and colour c
has radiant intensity I = P·c/(4π); a SPOT has the same on-axis intensity, limited to its cone
with Blender's smoothstep blend; a SUN gives irradiance E = strength·c on a surface facing it.
Area lights and emissive meshes: surface_lights.py; the sun's disc and the world:
environment.py; indirect light (VPLs): vpl.py.

- A POINT of `radius` r > 0 is Cycles' sphere light: sphere_light() makes it omni lights
  inside the sphere that project to a uniform disc, as a Lambertian sphere looks (soft
  shadows). It gives the same irradiance as the point at its centre to every receiver that
  sees the whole sphere, so with fewer than SPHERE_MIN_SAMPLES of the budget it stays that
  point (said in the statistics). A SPOT of radius r is the same ball of lights, each with
  the spot's cone.
- With Soft Falloff (Blender's default since 4.0; Cycles' point light that is not a sphere) the
  light is a disc of radius r facing each receiver: irradiance I·cosθ/(d² + r²), finite at
  any distance, where the sphere's is I·cosθ/d² (25 % more at d = 2r). Each light then carries
  a soft-falloff disc (its footprint, evaluated as I/(d² + s²): scene_data.h): the point at
  the centre with s = r, or a ball of SOFT_BALL·r with s² = SOFT_S2·r² (sphere_light).
- Budget: `settings.light_budget` point lights are shared over the emitters that can use more
  than one (area, emissive mesh, sun with an angle, world, point or spot with a radius) by
  their power, at least one each; a point or spot of radius 0 is always one light. Directional emitters are compared by the power they
  send through the scene's bounding disc, E·π·R².
- Lights of zero power are dropped before anything else; negative lights are refused by the
  Scene (SceneError), negative emission by surface_lights.emissive_triangles.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from .environment import check_world, sun_lights, world_lights, world_power
from .light_arrays import (DIRECTIONAL, NO_CONE, OMNI, ORIENTED, LightArrays, cone_power_factor,  # noqa: F401
                           luminance)
from .sampling import allocate, sphere_directions, stratified_2d
from .scene import Light, Scene, SceneError
from .settings import RenderSettings
from .surface_lights import (MIN_SPREAD, area_light, area_light_power, emissive_mesh, emissive_power,
                             emissive_triangles)


def light_axes(light: Light) -> tuple[np.ndarray, np.ndarray]:
    """(position, unit emission axis = the light's local −Z) in world space."""
    position, axis = batch_axes([light])
    return position[0], axis[0]


def batch_axes(lights: list[Light]) -> tuple[np.ndarray, np.ndarray]:
    """light_axes of many lights at once: N×3 positions and N×3 unit axes."""
    m = np.array([light.matrix_world for light in lights], np.float64).reshape(-1, 4, 4)
    axis = -m[:, :3, 2]
    norm = np.linalg.norm(axis, axis=1)
    bad = np.flatnonzero(~(norm > 0))
    if len(bad):
        raise ValueError(f"light '{lights[bad[0]].name}': its transform has no −Z axis (zero scale)")
    return m[:, :3, 3], axis / norm[:, None]


def point_lights(lights: list[Light]) -> LightArrays:
    """POINTs (radius 0) and SPOTs, one light each, in one batch (a scene may hold thousands).
    POINT: I = P·c/(4π), isotropic. SPOT: the on-axis intensity of a POINT of the same power,
    cut to the cone (spot_size is the full angle) with Blender's smoothstep over
    (1 - cos half angle)·blend."""
    position, axis = batch_axes(lights)
    color = np.array([light.color for light in lights], np.float64).reshape(-1, 3)
    power = np.array([light.power for light in lights], np.float64)
    cone_cos, cone_smooth = spot_cones(lights)
    # A soft-falloff light of radius r kept as its centre is exactly its disc on a receiver that
    # faces it (footprint πr²); a sphere light kept as its centre is the point.
    soft = np.array([np.pi * light.radius ** 2 if light.soft_falloff else 0.0 for light in lights], np.float64)
    return LightArrays.make(position, axis, color * power[:, None] / (4 * np.pi), OMNI, cone_cos, cone_smooth,
                            footprint=soft)


def spot_cones(lights: list[Light]) -> tuple[np.ndarray, np.ndarray]:
    """(cone_cos, cone_smooth) of each light: a SPOT's half angle cosine and Blender's blend
    width (1 - cos half angle)·blend; no cone for the others."""
    spot = np.array([light.type == "SPOT" for light in lights], bool)
    half = 0.5 * np.array([light.spot_size for light in lights], np.float64)
    blend = np.array([light.spot_blend for light in lights], np.float64)
    return np.where(spot, np.cos(half), NO_CONE), np.where(spot, (1.0 - np.cos(half)) * blend, 0.0)


SPHERE_MIN_SAMPLES = 32  # fewer would draw banded penumbrae
#: A soft-falloff light's ball of samples (module doc): SOFT_BALL·r wide, each sample a disc of
#: s² = SOFT_S2·r². Against the disc facing the receiver (Cycles' soft falloff), over receivers
#: facing it or tilted 60° at 1–8 radii: within 1.5 % from 1.25 r on, −5 % at r (the sphere, a
#: ball of r with s = 0, is +144 % at 1.25 r and +6 % at 4 r; the centre alone with s = r is exact
#: on a receiver facing it but draws hard shadows; a ball of 0.5 r is −3 % at 1.25 r and +0.7 %
#: at 2–4 r at best). Its penumbrae are those of a ball 0.4 times the disc's size
#: (test_exhaustive.py test01b).
SOFT_BALL, SOFT_S2 = 0.4, 0.92


def sphere_light(light: Light, count: int, rng: np.random.Generator) -> LightArrays:
    """POINT or SPOT of radius r, Cycles' sphere light (a Lambertian sphere, which looks like a
    uniform disc from every direction): `count` omni lights inside the sphere with density
    ∝ 1/√(r² − |x|²), the one whose projection along any direction is a uniform disc, each
    with I = P·c/(4π·count). So shadows get the sphere's penumbrae, and a receiver that sees
    the whole sphere gets the point's irradiance (test_lights.py: within 1 % at 2 r). Omni
    lights, unlike cosine emitters on the surface, keep lightcuts' clusters tight: each light
    reaches a receiver about equally. share_budget() gives it ≥ SPHERE_MIN_SAMPLES, or makes
    it a point. Radii: |x| = r sin φ with φ ∝ sin²φ on [0, π/2] (the density in spherical
    shells), stratified; directions stratified over the sphere."""
    position, axis = light_axes(light)
    directions = sphere_directions(stratified_2d(count, rng))
    u = (rng.permutation(count) + rng.random(count)) / count
    phi = np.linspace(0.0, 0.5 * np.pi, 4097)
    cdf = (2 * phi - np.sin(2 * phi)) / np.pi
    ball = light.radius * (SOFT_BALL if light.soft_falloff else 1.0)
    radius = ball * np.sin(np.interp(u, cdf, phi))
    intensity = np.asarray(light.color) * light.power / (4 * np.pi * count)
    cone_cos, cone_smooth = spot_cones([light])  # a SPOT's cone on every sample, measured from it
    soft = np.pi * SOFT_S2 * light.radius ** 2 if light.soft_falloff else 0.0
    return LightArrays.make(position + radius[:, None] * directions, axis, np.tile(intensity, (count, 1)), OMNI,
                            cone_cos[0], cone_smooth[0], footprint=soft)


@dataclass
class Emitter:
    """One thing that emits light, before it becomes point lights."""
    name: str
    type: str                  # POINT SPOT AREA SUN MESH WORLD
    power: np.ndarray          # RGB radiant power, W (directional: ∫L dω or E, W/m²)
    weight: float              # luminance power through the scene, for the budget
    sample: Callable[[int, np.random.Generator], LightArrays] | None
    fixed: bool = False        # always exactly one light
    light: Light | None = None # a POINT or SPOT; when fixed, made by point_lights() in one batch


@dataclass
class LightStats:
    """What light generation did, for the render statistics."""
    per_kind: dict = field(default_factory=dict)
    dropped_zero: int = 0
    unsupported: list = field(default_factory=list)
    emitters: list = field(default_factory=list)   # {name, type, lights, power}
    notes: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    vpl: dict = field(default_factory=dict)


def scene_radius(scene: Scene) -> float:
    """Radius of the bounding sphere of the (re-centred) geometry."""
    if not len(scene.vertices):
        return 0.5 * scene.extent
    lo, hi = scene.vertices.min(axis=0), scene.vertices.max(axis=0)
    return max(0.5 * float(np.linalg.norm(hi.astype(np.float64) - lo)), 1e-6)


def light_emitter(light: Light, disc_area: float, notes: list) -> Emitter:
    power = np.asarray(light.color, np.float64) * light.power
    if light.type in ("POINT", "SPOT"):
        cone_cos, cone_smooth = spot_cones([light])
        if cone_cos[0] >= -1.5:   # a spot (a point has no cone, factor 1: skip the integral, 0.2 ms a light)
            power = power * float(cone_power_factor(np.array([OMNI]), cone_cos, cone_smooth)[0])
        if light.radius > 0:
            return Emitter(light.name, light.type, power, luminance(power), lambda n, r: sphere_light(light, n, r),
                           light=light)
        return Emitter(light.name, light.type, power, luminance(power), None, True, light)
    if light.type == "SUN":
        return Emitter(light.name, "SUN", power, luminance(power) * disc_area,
                       lambda n, r: sun_lights(light, n, r), fixed=light.angle <= 0)
    p = area_light_power(light)
    if light.spread < MIN_SPREAD:
        notes.append(f"light '{light.name}': spread {np.degrees(light.spread):g}° rendered as the narrowest "
                     f"cone, {np.degrees(MIN_SPREAD):g}°")
    return Emitter(light.name, "AREA", p, luminance(p), lambda n, r: area_light(light, n, r))


def collect_emitters(scene: Scene, stats: LightStats) -> list[Emitter]:
    """Every emitter of the scene with positive power, in a fixed order."""
    disc_area = np.pi * scene_radius(scene) ** 2
    emitters = []
    for light in scene.lights:
        if light.power == 0 or max(light.color) == 0:
            stats.dropped_zero += 1
            continue
        e = light_emitter(light, disc_area, stats.notes)
        if not e.weight > 0:
            stats.dropped_zero += 1
            continue
        emitters.append(e)
    tris, radiance = emissive_triangles(scene)
    for obj in np.unique(scene.tri_object[tris]) if len(tris) else []:
        mine = scene.tri_object[tris] == obj
        t, L = tris[mine], radiance[mine]
        name = scene.object_names[obj] if obj < len(scene.object_names) else f"object {obj}"
        p = emissive_power(scene, t, L)
        emitters.append(Emitter(name, "MESH", p, luminance(p),
                                lambda n, r, t=t, L=L: emissive_mesh(scene, t, L, n, r)))
    stats.notes.extend(check_world(scene.world))
    wp = world_power(scene.world)
    if luminance(wp) > 0:
        emitters.append(Emitter("World", "WORLD", wp, luminance(wp) * disc_area,
                                lambda n, r: world_lights(scene.world, n, r)))
    return emitters


MAX_LISTED = 16  # points or spots listed one by one in the statistics; more are summed per type


def record_emitters(stats: LightStats, single: list[Emitter]) -> None:
    """Statistics of the one-light emitters: each, or per type when a scene has many."""
    for kind in ("POINT", "SPOT"):
        mine = [e for e in single if e.type == kind]
        if len(mine) <= MAX_LISTED:
            stats.emitters.extend({"name": e.name, "type": kind, "lights": 1, "power": [float(x) for x in e.power]}
                                  for e in mine)
        else:
            total = np.sum([e.power for e in mine], axis=0)
            stats.emitters.append({"name": f"{len(mine)} {kind.lower()} lights", "type": kind, "lights": len(mine),
                                   "power": [float(x) for x in total]})


def share_budget(emitters: list[Emitter], budget: int, stats: LightStats) -> np.ndarray:
    """Lights per emitter: 1 for a fixed one, the rest of the budget shared by weight. A sphere
    light whose share is below SPHERE_MIN_SAMPLES becomes the point at its centre (fixed, in
    place in `emitters`), and the budget is shared again among the others."""
    points = []
    while True:
        flexible = [i for i, e in enumerate(emitters) if not e.fixed]
        counts = np.ones(len(emitters), np.int64)
        if flexible:
            counts[flexible] = allocate(np.array([emitters[i].weight for i in flexible]),
                                        max(budget - (len(emitters) - len(flexible)), 0))
        small = [i for i in flexible if emitters[i].light is not None and counts[i] < SPHERE_MIN_SAMPLES]
        if not small:
            break
        for i in small:
            emitters[i] = replace(emitters[i], fixed=True, sample=None)
            points.append(emitters[i].name)
    if points:
        names = ", ".join(f"'{n}'" for n in points[:3]) + (", ..." if len(points) > 3 else "")
        stats.notes.append(f"{len(points)} point or spot light(s) with a radius ({names}) got fewer than "
                           f"{SPHERE_MIN_SAMPLES} samples of the light budget: rendered as points (sharp shadows)")
    return counts


# The core sums light intensities in float32 (cluster intensities, light trees; its bounds
# multiply them by material × geometric terms): a scene whose lights together exceed this is
# refused up front, naming its strongest light, instead of overflowing to Inf or NaN. 1e30 W
# leaves 3e8 of headroom below float32's 3.4e38 for those products.
MAX_TOTAL_POWER = 1e30


def check_total_power(emitters: list["Emitter"]) -> None:
    """SceneError when the emitters' summed power (float64, W; suns W/m²) exceeds MAX_TOTAL_POWER."""
    if not emitters:
        return
    power = np.array([np.max(e.power) for e in emitters], np.float64)
    total = float(power.sum())
    if total <= MAX_TOTAL_POWER:
        return
    strongest = emitters[int(np.argmax(power))]
    what = {"MESH": "object", "WORLD": "the world"}.get(strongest.type, "light")
    raise SceneError(f"{what} '{strongest.name}': power {power.max():.3g} W; the scene's lights total {total:.3g} W, "
                     f"above the {MAX_TOTAL_POWER:.0e} W the core can sum without overflow: lower its strength")


def direct_lights(scene: Scene, settings: RenderSettings, stats: LightStats) -> LightArrays:
    """Point lights of every emitter, the budget shared by power (module doc)."""
    emitters = collect_emitters(scene, stats)
    check_total_power(emitters)
    counts = share_budget(emitters, settings.light_budget, stats)
    single = [e for e in emitters if e.fixed and e.light is not None]
    parts = [point_lights([e.light for e in single])] if single else []
    record_emitters(stats, single)
    for i, (e, n) in enumerate(zip(emitters, counts)):
        if e.fixed and e.light is not None:
            continue
        lights = e.sample(int(n), np.random.default_rng([settings.seed, i]))
        parts.append(lights)
        stats.emitters.append({"name": e.name, "type": e.type, "lights": len(lights),
                               "power": [float(x) for x in e.power]})
    return LightArrays.concat(parts)


def generate_lights(scene: Scene, settings: RenderSettings, tracer=None) -> tuple[LightArrays, LightStats]:
    """All point lights: the emitters' (direct) and, with `settings.indirect`, the VPLs of
    instant radiosity traced with `tracer` (built from the scene when not given)."""
    from .vpl import add_vpls   # vpl.py needs the tracer module; import it only when used
    stats = LightStats()
    lights = direct_lights(scene, settings, stats)
    lights = add_vpls(scene, settings, lights, stats, tracer)
    stats.per_kind = {name: int(np.sum(lights.kind == k))
                      for k, name in ((OMNI, "omni"), (ORIENTED, "oriented"), (DIRECTIONAL, "directional"))}
    return lights, stats
