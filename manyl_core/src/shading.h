// Shading model: the Principled BSDF as Cycles 5.0 evaluates it (blender/cycles,
// src/kernel/svm/closure.h, svm_node_closure_bsdf, case CLOSURE_BSDF_PRINCIPLED_ID), for base
// colour, metallic, roughness, IOR, Specular IOR Level and specular tint. Per gather point,
// with view wo and light wi (cosθ against the shading normal n):
//
//   f·cosθi = metallic · F82(wi·h) · ms_m · D·G2/(4 cosθo)                      (metal lobe)
//           + (1 − metallic) · [ F_d(wi·h) · ms_d · D·G2/(4 cosθo)              (specular layer)
//                               + w_layer(cosθo) · base/π · cosθi ]              (diffuse base)
//
//  - D: GGX with α = roughness² (clamped to kMinAlpha: a perfect mirror reflects no point
//    light); G2: height-correlated Smith (Heitz 2014, "Understanding the Masking-Shadowing
//    Function", eq. 99; Cycles bsdf_microfacet_eval).
//  - Metal: F82-tint Fresnel with F0 = base colour and the tint at 82° = specular tint (Kutz et
//    al. 2021; Cycles bsdf_microfacet_setup_fresnel_f82_tint), fresnel.h.
//  - Specular layer: F0 = ((IOR−1)/(IOR+1))² · 2·Specular IOR Level and η = ior_from_f0(F0)
//    (the IOR itself when the level is 0.5; Cycles "Apply IOR adjustment"); no layer when η = 1
//    (level 0). Its Fresnel is the real dielectric Fresnel remapped from [F0(η), 1] to
//    [F0·tint, 1]: F_d = lerp(F0·tint, 1, (F(wi·h, η) − F0(η))/(1 − F0(η))) (Cycles
//    generalized_schlick_fresnel, exponent < 0).
//  - Multiscatter GGX (Blender's default distribution): each lobe is scaled by
//    ms = 1 + F_ms(1 − E)/E, F_ms = F_ss·E_avg/(1 − F_ss(1 − E_avg)), E = E(r, cosθo) and E_avg
//    the GGX albedo tables (ggx_albedo.h), F_ss the lobe's average Fresnel (Turquin 2019, "A
//    Practical Multiple Scattering Compensation for Microfacet Models", with Kulla & Conty's
//    Fresnel term; Cycles microfacet_ggx_preserve_energy). Single-scattering GGX: ms = 1.
//  - The diffuse base sits under the specular layer, weighted by what the layer does not
//    reflect: w_layer = clamp(1 − max_rgb(k · lerp(F0·tint, 1, s(r, cosθo, F0^¼))), 0, 1),
//    s the tabulated Fresnel factor (ggx_albedo.h), k = E + F_ms(1 − E) for Multiscatter GGX
//    (the factor Cycles folds into the layer's closure weight) and 1 for GGX (Cycles
//    closure_layering_weight with bsdf_albedo). It depends on the view only: per gather point
//    it is computed once (ViewTerms), as are the lobes' multiscatter factors.
// Ignored: coat, sheen, subsurface, transmission, anisotropy, thin film, diffuse roughness.
// Textures arrive as materials of their own, one per textured point (textures.py, materials.py);
// a bump- or normal-mapped point also carries its smooth normal (bump_shadowing below).
// IOR below 1 is taken as 1/IOR.
#pragma once

#include <algorithm>
#include <cmath>

#include "scene_data.h"

namespace manyl {

constexpr float kMinAlpha = 2e-3f;    ///< smallest GGX α (roughness² clamped)
/// Smallest GGX α an indirect light (a VPL) sees: instant radiosity's VPLs stand in for light
/// reflected off diffuse surfaces, and a near-mirror lobe would turn each into a visible dot;
/// a lobe no sharper than roughness 0.3 keeps them smooth (the usual regularisation of VPL
/// rendering). Direct lights see the material's own α.
constexpr float kIndirectMinAlpha = 0.09f;
constexpr float kMinCosView = 1e-2f;  ///< cosθo used at grazing views (eval and bounds agree)

/// The BSDF of one material, ready to evaluate (view-independent parts).
struct Bsdf {
    Vec3 base_diffuse;       ///< base·(1 − metallic)/π: the diffuse base before the layer's weight
    float alpha = 1.f;       ///< GGX roughness α
    bool glossy = false;     ///< a metal lobe or a specular layer exists
    bool multiscatter = true;  ///< Multiscatter GGX (else single-scattering GGX)
    float dielectric_weight = 0.f;  ///< 1 − metallic when the specular layer exists (η ≠ 1), else 0
    float eta = 1.f;                ///< the layer's (adjusted) IOR
    float dielectric_f0_real = 0.f; ///< F0 of η
    Vec3 dielectric_f0;             ///< min(F0·specular tint, 1)
    float metal_weight = 0.f;       ///< metallic
    Vec3 metal_f0, metal_b;         ///< F82-tint: F0 = base colour, B from the specular tint
};

/// Bsdf of material `m` (an out-of-range index was mapped to the default on export).
Bsdf make_bsdf(const Materials &materials, int32_t m);

/// The GGX α an indirect light sees at `b`.
inline float indirect_alpha(const Bsdf &b) { return std::max(b.alpha, kIndirectMinAlpha); }

/// Each glossy lobe's weight × its multiscatter factor (RGB) at one view and α.
struct LobeScales {
    Vec3 dielectric, metal;
};

/// The lobes' weights × multiscatter factors at view cosine `cos_o` for GGX α `alpha`.
LobeScales lobe_scales(const Bsdf &bsdf, float cos_o, float alpha);

/// w_layer: the fraction of the diffuse base the specular layer lets through at view cosine `cos_o`.
float diffuse_layer_weight(const Bsdf &bsdf, float cos_o);

/// The view-dependent factors of a Bsdf at one view direction, computed once per gather point.
struct ViewTerms {
    Vec3 wo;                 ///< the view they belong to (eval_bsdf_cos recomputes for another)
    Vec3 diffuse;            ///< base_diffuse × w_layer
    LobeScales lobes;        ///< at the material's α
    LobeScales indirect_lobes;  ///< at indirect_alpha
};

ViewTerms view_terms(const Bsdf &bsdf, Vec3 n, Vec3 wo);

/// Diffuse albedo of the material as light paths see it: base·(1 − metallic)·w_layer averaged
/// over the hemisphere of views, cosine-weighted (2∫w_layer(μ)μ dμ): the reflectance of a
/// diffuse VPL, which is seen from every direction.
Vec3 diffuse_albedo(const Bsdf &bsdf);

/// A gather point with its BSDF, the unit of light evaluation.
struct ShadingPoint {
    Vec3 p, n, ng, wo;
    Bsdf bsdf;
    ViewTerms view;  ///< view_terms(bsdf, n, wo); a ShadingPoint built without them still evaluates
    float offset = 0.f;  ///< how far shadow rays start off the surface along ng (rays.h)
    /// A bump- or normal-mapped point: `n` is the perturbed normal, `ns` the smooth one it came
    /// from; eval_bsdf_cos applies Cycles' bump shadowing term (closure/bsdf.h).
    bool bumped = false;
    Vec3 ns;
};

/// Cycles bump_shadowing_term (closure/bsdf.h) for light direction wi: 0 when wi and the
/// perturbed normal lie on opposite sides of the smooth one's surface, else for the diffuse
/// lobe Smith's G1 of GGX with α² = saturate(tan²θd / 8), θd the angle between the normals.
/// Returns (the factor on every lobe, the extra factor on the diffuse lobe).
struct BumpShadowing {
    float all = 1.f, diffuse = 1.f;
};
BumpShadowing bump_shadowing(const ShadingPoint &sp, Vec3 wi);

ShadingPoint make_shading_point(Vec3 p, Vec3 n, Vec3 ng, Vec3 wo, const Bsdf &bsdf, float offset = 0.f);
ShadingPoint make_shading_point(const GatherPoints &gather, const Materials &materials, size_t i);

/// GGX normal distribution D(cosθh) for roughness α.
float ggx_d(float cos_h, float alpha);

/// The specular layer's Fresnel F_d at cosine `cos_d` (per channel, in [0, 1]).
Vec3 dielectric_fresnel(const Bsdf &bsdf, float cos_d);

/// f(wo, wi)·cosθi for unit wi; 0 below the shading surface. `alpha` ≥ the material's replaces
/// its GGX α (indirect lights: kIndirectMinAlpha).
Vec3 eval_bsdf_cos(const ShadingPoint &sp, Vec3 wi, float alpha);
inline Vec3 eval_bsdf_cos(const ShadingPoint &sp, Vec3 wi) { return eval_bsdf_cos(sp, wi, sp.bsdf.alpha); }

/// The unoccluded contribution of one light and the shadow ray that decides it.
struct LightSample {
    Vec3 value;       ///< radiance towards the viewer, W/(m² sr)
    Vec3 origin, dir; ///< shadow ray, origin already offset off the surface
    float tmax = 0.f;
    bool clamped = false;  ///< the geometric term hit the VPL clamp
    float unclamped_scale = 1.f;  ///< unclamped / clamped geometric term (≥ 1)
    /// Write the shadow ray into slot `i` of a method's request buffers (ray_client.h).
    void store_ray(float *origins, float *directions, float *tmaxes, size_t i) const {
        origin.store(origins + 3 * i);
        dir.store(directions + 3 * i);
        tmaxes[i] = tmax;
    }
};

/// One point light of PointLights in one place (68 bytes): what evaluate_light reads, for
/// methods that evaluate lights in random order (lightcuts' representatives) and would
/// otherwise miss the cache once per PointLights array.
struct LightRecord {
    static constexpr int32_t kIndirectBit = 1 << 8;  ///< in `kind`: an indirect light (a VPL)
    Vec3 position, direction, intensity;
    int32_t kind = kOmni;  ///< LightKind, | kIndirectBit for an indirect light
    float cone_cos = -2.f, cone_smooth = 0.f;
    float footprint_radius = 0.f;  ///< oriented: radius of its footprint disc (footprint.h); omni: of its soft-falloff disc; 0: a point
    int32_t material = -1;         ///< oriented: a BSDF VPL's material; -1: a cosine emitter
    Vec3 incoming;                 ///< a BSDF VPL's unit direction back to where its light came from
    float spread_tan = 0.f;        ///< oriented: tan a of its spread (0: none; PointLights::spread)
    float spread_norm = 0.f;       ///< oriented: spread_normalization(a)
};

/// Cycles' normalisation of the spread profile, 1/(tan a − a), so that the profile keeps the
/// power: ∫ cosθ·(tan a − tanθ)/(tan a − a) dω over θ < a is π, as the cosine emitter's
/// (Cycles, src/scene/light.cpp, `normalize_spread`; for a ≤ 0.05 its series 3/a³ as Cycles).
float spread_normalization(float tan_half_spread);

/// Cycles' soft-box spread attenuation of a cosine emitter of unit normal m towards unit
/// direction w (cosθ = m·w > 0): max(0, (tan a − tanθ)·norm), tanθ = |w × m|/(w·m) as Cycles'
/// tan_angle, exact near the normal where √(1 − cos²)/cos loses digits (Cycles,
/// src/kernel/light/area.h, area_light_spread_attenuation); largest on the normal, tan a·norm.
inline float spread_attenuation(Vec3 w, Vec3 m, float spread_tan, float spread_norm) {
    const float tan_theta = length(cross(w, m)) / dot(w, m);
    return std::max((spread_tan - tan_theta) * spread_norm, 0.f);
}

/// The shading point of a BSDF VPL (its position, normal, wo = the direction its light came
/// from, its material's BSDF).
ShadingPoint vpl_shading_point(const LightRecord &light, const Materials &materials);

/// A BSDF VPL's emission factor towards unit direction w (RGB, radiant intensity per unit flux):
/// f(incoming, w)·cosθw by eval_bsdf_cos with wo = incoming — the reciprocal form of
/// f(w ← incoming), exact for a reciprocal BSDF — at the lobe indirect lights see
/// (indirect_alpha).
Vec3 vpl_emission(const ShadingPoint &vpl, Vec3 w);

/// Upper bound over every direction w of max_channel(vpl_emission(vpl, w)) (the light tree's
/// emission_max of a BSDF VPL), from material_bound over the whole sphere.
float vpl_emission_bound(const ShadingPoint &vpl);

LightRecord light_record(const PointLights &lights, size_t i);

/// Evaluate `light` at `sp`. Returns false when it cannot contribute (behind the surface,
/// outside its cone, facing away, zero), so no ray is needed.
bool evaluate_light(const LightRecord &light, const ShadingPoint &sp, const ShadingOptions &options,
                    LightSample *out);

/// Evaluate light `i` of `lights` (the same arithmetic as the LightRecord form).
inline bool evaluate_light(const PointLights &lights, size_t i, const ShadingPoint &sp,
                           const ShadingOptions &options, LightSample *out) {
    return evaluate_light(light_record(lights, i), sp, options, out);
}

}  // namespace manyl
