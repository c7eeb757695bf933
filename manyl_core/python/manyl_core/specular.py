"""Mirrors and glass: what a camera path does at a specular surface (docs/DESIGN.md, "Specular
camera paths").

Point lights cannot light a perfect mirror (a delta lobe reflects none of them), so, as the
Lightcuts paper does for its gather points (Walter et al. 2005, "Lightcuts", sec. 5: eye rays
are traced through specular surfaces until a non-specular one), a camera ray that hits a
specular surface continues — reflected, or Fresnel-weighted reflected and refracted — carrying
an RGB throughput, until a surface where the many-light method gathers. The surface's
non-specular part (the diffuse base under a smooth dielectric layer) still gathers there.

Which lobes are specular: every lobe of a material whose roughness is below
SPECULAR_ROUGHNESS (metal, specular layer, glass), and the transmission of any material
(Principled Transmission Weight, the Glass BSDF): the core shades no transmission, so rough
glass is traced as smooth glass (its blur is lost; the exporter warns).

Fresnel and tints as Cycles 5.0 sets them up (blender/cycles, src/kernel/svm/closure.h,
svm_node_closure_bsdf): the metal lobe's F82-tint Fresnel (fresnel.h); the dielectric layer's
remapped real Fresnel lerp(F0·tint, 1, s); Principled transmission a glass closure of weight
(1 − metallic)·transmission with F = lerp(F0(ior)·specular tint, 1, s), refraction tinted by
√base colour at each interface (generalized_schlick_setup in bsdf_microfacet.h); the Glass
BSDF reflection and refraction both tinted by its colour, F the real Fresnel.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .scene import Material

#: Roughness below which a material's lobes are perfect mirrors: √kMinAlpha (shading.h), the
#: roughness below which the point-light shading already clamps GGX α to 2e-3 (a lobe about
#: 2.5° wide; its blur is ignored here). Rougher lobes are gathered as before (their sharp
#: reflections of the scene come only from VPLs: README, Known limitations). Cycles itself
#: treats α ≤ 1e-4 (roughness 0.01) as singular.
SPECULAR_ROUGHNESS = 0.0447


@dataclass
class PathLimits:
    """Cycles' Light Paths bounces (Total, Glossy, Transmission) as Cycles applies them to a
    camera path (src/kernel/integrator/path_state.h, path_state_next, whose limits are the
    user's + 1, as Cycles' Integrator::device_update sets them): after a reflection the glossy count, after a
    refraction the transmission count, and the total count grow by one; when one exceeds its
    setting the next surface shows only its emission. `splits`: the first `splits` events
    of a path that both reflect and refract follow both branches; later ones choose one."""
    max_bounces: int = 12
    glossy_bounces: int = 4
    transmission_bounces: int = 12
    splits: int = 4

    def __post_init__(self):
        for name in ("max_bounces", "glossy_bounces", "transmission_bounces", "splits"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise ValueError(f"{name} must be an integer ≥ 0, got {value!r}")
        if self.splits > 8:
            raise ValueError(f"splits must be at most 8 (2^8 branches per camera sample), got {self.splits}")


def is_delta(m: Material) -> bool:
    """Every lobe of `m` is a perfect mirror (roughness below SPECULAR_ROUGHNESS)."""
    return m.roughness < SPECULAR_ROUGHNESS


def is_specular(m: Material) -> bool:
    """A camera path continues at `m`: a mirror-smooth lobe, or transmission."""
    return is_delta(m) or m.transmission > 0


def _layer(m: Material):
    """(η, F0 of η, F0·tint) of the Principled specular layer after Specular IOR Level
    (shading.cpp make_bsdf; Cycles closure.h "Apply IOR adjustment"); η = 1: no layer."""
    ior = max(m.ior, 1e-5)
    ior = 1.0 / ior if ior < 1.0 else ior
    f0 = f0_from_ior(ior)
    eta = ior
    if m.specular_ior_level != 0.5:
        f0 *= 2.0 * m.specular_ior_level
        s = np.sqrt(np.clip(f0, 0.0, 0.99))
        eta = (1 + s) / (1 - s)
    return eta, f0_from_ior(eta), np.minimum(np.asarray(m.specular_tint) * f0, 1.0)


def gathered_material(m: Material) -> Material:
    """What the point lights see of `m` (the core shades this; materials.make_materials): a
    mirror-smooth material keeps only its diffuse base, base·(1 − metallic)·(1 − transmission),
    its layer's weight w_layer applied per gather point (scatter()); rough materials are
    unchanged (their transmission's share is taken off per gather point)."""
    if not is_delta(m):
        return m
    t = (1.0 - m.metallic) * (1.0 - m.transmission)
    return replace(m, base_color=tuple(float(c) * t for c in m.base_color), metallic=0.0,
                   specular_ior_level=0.0, transmission=0.0)


def f0_from_ior(eta):
    return ((eta - 1.0) / (eta + 1.0)) ** 2


def fresnel_dielectric(cos_i, eta):
    """Unpolarised dielectric Fresnel reflectance at incidence cosine cos_i for relative IOR η
    (Cycles bsdf_util.h fresnel_dielectric_cos; fresnel.h has the same rearranged form); 1
    under total internal reflection."""
    c = np.abs(np.asarray(cos_i, np.float64))
    eta = np.asarray(eta, np.float64)
    e = (eta - 1.0) * (eta + 1.0)
    g2 = e + c * c
    tir = ~(g2 > 0)
    g = np.sqrt(np.where(tir, 1.0, g2))
    with np.errstate(divide="ignore", invalid="ignore"):
        g_minus_c = e / (g + c)
        a = g_minus_c / (g + c)
        b = (c * (g + c) - 1.0) / (c * g_minus_c + 1.0)
        f = np.minimum(0.5 * a * a * (1.0 + b * b), 1.0)
    return np.where(tir, 1.0, f)


def fresnel_f82(cos_i, f0, tint):
    """The F82-tint conductor Fresnel per channel (Kutz et al. 2021; Cycles fresnel_f82 with
    fresnel_f82tint_B), rows of f0 and tint, in [0, 1]."""
    f = 6.0 / 7.0
    f5 = f ** 5
    b = (f0 + (1.0 - f0) * f5) * (7.0 / (f5 * f)) * (1.0 - np.minimum(tint, 1.0))
    s = np.clip(1.0 - cos_i, 0.0, 1.0)[:, None]
    out = f0 + (1.0 - f0) * s ** 5 - b * (cos_i[:, None] * s ** 6)
    return np.clip(out, 0.0, 1.0)


class SpecularTable:
    """Per-material constants of the specular lobes, for vectorised scattering."""

    def __init__(self, materials: list[Material]):
        k = len(materials)
        self.specular = np.array([is_specular(m) for m in materials], bool)
        self.any = bool(self.specular.any())
        delta = np.array([is_delta(m) for m in materials], bool)
        metallic = np.array([m.metallic for m in materials], np.float64)
        trans = np.array([m.transmission for m in materials], np.float64)
        base = np.array([m.base_color for m in materials], np.float64).reshape(k, 3)
        tint = np.array([m.specular_tint for m in materials], np.float64).reshape(k, 3)
        glass = np.array([m.glass for m in materials], bool)
        # Metal lobe (mirror-smooth only): metallic · F82(F0 = base colour, tint).
        self.metal = np.where(delta, metallic, 0.0)
        self.metal_f0 = np.clip(base, 0.0, 1.0)
        self.metal_tint = tint
        # Specular layer over the diffuse base (mirror-smooth only).
        layers = [_layer(m) for m in materials]
        self.layer_eta = np.array([l[0] for l in layers])
        self.layer_f0_real = np.array([l[1] for l in layers])
        self.layer_f0 = np.array([l[2] for l in layers]).reshape(k, 3)
        has_layer = (self.layer_eta != 1.0) & (metallic < 1.0)
        self.layer = np.where(delta & has_layer, (1.0 - metallic) * (1.0 - trans), 0.0)
        # Glass: weight (1 − metallic)·transmission, always traced as smooth.
        self.glass = (1.0 - metallic) * trans
        self.glass_ior = np.array([max(m.ior, 1e-5) for m in materials])
        self.glass_f0 = np.where(glass[:, None], 1.0, tint) * f0_from_ior(self.glass_ior)[:, None]
        self.glass_f0_real = f0_from_ior(self.glass_ior)
        # Transmission tints take the base colour clamped to [0, 1], as Cycles' (its diffuse
        # base alone keeps a colour above 1).
        clamped = np.clip(base, 0.0, 1.0)
        self.reflect_tint = np.where(glass[:, None], clamped, 1.0)
        self.refract_tint = np.where(glass[:, None], clamped, np.sqrt(clamped))
        # The gather point's share at a specular surface: delta materials gather their base
        # (gathered_material) × w_layer; rough ones lose their transmission's share.
        self.delta = delta
        gathered = [gathered_material(m) for m in materials]
        self.gathers = np.array([max(g.base_color) > 0 or (not is_delta(m)) for g, m in zip(gathered, materials)], bool)

    def scatter(self, mat, cos_o, backfacing):
        """At hits of materials `mat` (specular ones) with view cosine cos_o against the
        viewer-side shading normal: (R, T, gather weight, η) — the RGB weights of the mirror
        reflection and of the refraction, the weight of the gather point left at the surface,
        and the relative IOR of the refraction (1/ior seen from inside)."""
        cos_o = np.clip(cos_o, 1e-6, 1.0)
        R = self.metal[mat, None] * fresnel_f82(cos_o, self.metal_f0[mat], self.metal_tint[mat])
        f0r = self.layer_f0_real[mat]
        s = np.clip((fresnel_dielectric(cos_o, self.layer_eta[mat]) - f0r) / np.maximum(1.0 - f0r, 1e-12), 0.0, 1.0)
        f_layer = self.layer_f0[mat] + (1.0 - self.layer_f0[mat]) * s[:, None]
        R += self.layer[mat, None] * f_layer
        eta = np.where(backfacing, 1.0 / self.glass_ior[mat], self.glass_ior[mat])
        f0g = self.glass_f0_real[mat]
        s = np.clip((fresnel_dielectric(cos_o, eta) - f0g) / np.maximum(1.0 - f0g, 1e-12), 0.0, 1.0)
        f_glass = self.glass_f0[mat] + (1.0 - self.glass_f0[mat]) * s[:, None]
        g = self.glass[mat, None]
        R += g * f_glass * self.reflect_tint[mat]
        T = g * (1.0 - f_glass) * self.refract_tint[mat]
        # Diffuse base under a smooth layer: w_layer = 1 − max_rgb(F_layer) (Cycles
        # closure_layering_weight with the singular lobe's albedo F); rough: 1 − glass weight.
        w_layer = np.where(self.layer[mat] > 0, np.clip(1.0 - f_layer.max(axis=1), 0.0, 1.0), 1.0)
        gather = np.where(self.delta[mat], w_layer, 1.0 - self.glass[mat]) * self.gathers[mat]
        return R, T, gather, eta


def reflect(wo, n):
    """Mirror direction of wo (towards the viewer) about unit n."""
    return 2.0 * np.sum(wo * n, axis=1, keepdims=True) * n - wo


def refract(wo, n, eta):
    """Refracted direction for wo (towards the viewer, on n's side) through an interface of
    relative IOR η = n_inside / n_outside (pbrt-v4 Refract); the rows under total internal
    reflection (returned mask False) get zeros."""
    cos_i = np.sum(wo * n, axis=1)
    sin2_t = (1.0 - cos_i ** 2) / eta ** 2
    ok = sin2_t < 1.0
    cos_t = np.sqrt(np.clip(1.0 - sin2_t, 0.0, 1.0))
    wt = -wo / eta[:, None] + (cos_i / eta - cos_t)[:, None] * n
    wt /= np.maximum(np.linalg.norm(wt, axis=1, keepdims=True), 1e-30)
    return np.where(ok[:, None], wt, 0.0), ok
