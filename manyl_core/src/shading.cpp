#include "shading.h"

#include <stdexcept>

#include "bounds.h"
#include "footprint.h"
#include "fresnel.h"
#include "ggx_albedo.h"
#include "rays.h"

namespace manyl {

Bsdf make_bsdf(const Materials &materials, int32_t m) {
    Bsdf b;
    const Vec3 one{1.f, 1.f, 1.f};
    const Vec3 base = Vec3::load(&materials.base_color[3 * m]);
    const float metal = std::clamp(materials.metallic[m], 0.f, 1.f);
    const float r = materials.roughness[m];
    b.alpha = std::max(r * r, kMinAlpha);
    b.multiscatter = materials.multiscatter.empty() || materials.multiscatter[m];
    b.base_diffuse = base * ((1.f - metal) * kInvPi);
    // Materials built without the specular-layer arrays get Blender's defaults (1.5, 0.5, white).
    const Vec3 tint = materials.specular_tint.empty() ? one : vmax(Vec3::load(&materials.specular_tint[3 * m]), Vec3{});
    // Metal lobe (Cycles closure.h "Metallic component"): F0 = base colour, F82 tint ≤ 1.
    if (metal > 0.f) {
        b.metal_weight = metal;
        b.metal_f0 = vmin(vmax(base, Vec3{}), one);
        const Vec3 f82 = vmin(tint, one);
        if (!(f82.x == 1.f && f82.y == 1.f && f82.z == 1.f)) b.metal_b = f82_tint_b(b.metal_f0, f82);
    }
    // Specular layer (Cycles closure.h "Apply IOR adjustment", "Specular component").
    float ior = std::max(materials.ior.empty() ? 1.5f : materials.ior[m], 1e-5f);
    if (ior < 1.f) ior = 1.f / ior;
    const float level = std::max(materials.specular_ior_level.empty() ? 0.5f : materials.specular_ior_level[m], 0.f);
    float eta = ior, f0 = f0_from_ior(ior);
    if (level != 0.5f) {
        f0 *= 2.f * level;
        eta = ior_from_f0(f0);
    }
    if (eta != 1.f && metal < 1.f) {
        b.dielectric_weight = 1.f - metal;
        b.eta = eta;
        b.dielectric_f0_real = f0_from_ior(eta);
        b.dielectric_f0 = vmin(tint * f0, one);
    }
    b.glossy = b.metal_weight > 0.f || b.dielectric_weight > 0.f;
    return b;
}

// z = F0^¼ = √|(η−1)/(η+1)|, the third axis of the Fresnel-factor table (Cycles
// bsdf_microfacet_estimate_albedo).
static float ior_axis(float eta) { return std::sqrt(std::fabs((eta - 1.f) / (eta + 1.f))); }

// Multiscatter GGX's factor on a lobe of average Fresnel `f_ss` (Cycles
// microfacet_ggx_preserve_energy): 1 + F_ms(1 − E)/E with F_ms = F_ss·E_avg/(1 − F_ss(1 − E_avg)).
static Vec3 multiscatter_factor(Vec3 f_ss, float e, float e_avg) {
    const Vec3 one{1.f, 1.f, 1.f};
    const float missing = (1.f - e) / e;
    auto fms = [&](float f) { return f * e_avg / (1.f - f * (1.f - e_avg)); };
    return one + Vec3{fms(f_ss.x), fms(f_ss.y), fms(f_ss.z)} * missing;
}

// The specular layer's average Fresnel: lerp(F0·tint, 1, s_ss), s_ss the remapped average of
// the real Fresnel (Cycles bsdf_microfacet_setup_fresnel_generalized_schlick).
static Vec3 dielectric_average_fresnel(const Bsdf &b) {
    const float f0 = b.dielectric_f0_real;
    const float s = std::clamp((fresnel_dielectric_average(b.eta) - f0) / (1.f - f0), 0.f, 1.f);
    return b.dielectric_f0 + (Vec3{1.f, 1.f, 1.f} - b.dielectric_f0) * s;
}

LobeScales lobe_scales(const Bsdf &b, float cos_o, float alpha) {
    LobeScales l;
    l.dielectric = Vec3{1.f, 1.f, 1.f} * b.dielectric_weight;
    l.metal = Vec3{1.f, 1.f, 1.f} * b.metal_weight;
    if (!b.multiscatter || !b.glossy) return l;
    const float rough = std::sqrt(alpha);
    const float e = std::max(ggx_albedo(rough, cos_o), 1e-3f), e_avg = ggx_albedo_average(rough);
    if (b.dielectric_weight > 0.f) l.dielectric = l.dielectric * multiscatter_factor(dielectric_average_fresnel(b), e, e_avg);
    if (b.metal_weight > 0.f) l.metal = l.metal * multiscatter_factor(fresnel_f82_average(b.metal_f0, b.metal_b), e, e_avg);
    return l;
}

float diffuse_layer_weight(const Bsdf &b, float cos_o) {
    if (!(b.dielectric_weight > 0.f)) return 1.f;
    const Vec3 one{1.f, 1.f, 1.f};
    const float rough = std::sqrt(b.alpha);
    const float s = ggx_dielectric_fresnel_factor(rough, cos_o, ior_axis(b.eta));
    Vec3 albedo = b.dielectric_f0 + (one - b.dielectric_f0) * s;
    if (b.multiscatter) {
        // Cycles multiplies the layer's closure weight by E + F_ms(1 − E) (the "darkening").
        const float e = std::max(ggx_albedo(rough, cos_o), 1e-3f);
        const Vec3 ms = multiscatter_factor(dielectric_average_fresnel(b), e, ggx_albedo_average(rough));
        albedo = albedo * (ms * e);
    }
    return std::clamp(1.f - max_component(albedo), 0.f, 1.f);
}

ViewTerms view_terms(const Bsdf &b, Vec3 n, Vec3 wo) {
    ViewTerms v;
    v.wo = wo;
    const float cos_o = std::max(dot(n, wo), kMinCosView);
    v.diffuse = b.base_diffuse * diffuse_layer_weight(b, cos_o);
    v.lobes = lobe_scales(b, cos_o, b.alpha);
    v.indirect_lobes = indirect_alpha(b) == b.alpha ? v.lobes : lobe_scales(b, cos_o, indirect_alpha(b));
    return v;
}

Vec3 diffuse_albedo(const Bsdf &b) {
    constexpr int kViews = 32;
    double w = 0.0;
    for (int i = 0; i < kViews; ++i) {
        const float mu = (i + 0.5f) / kViews;
        w += 2.0 * mu * diffuse_layer_weight(b, std::max(mu, kMinCosView)) / kViews;
    }
    return b.base_diffuse * float(w * kPi);
}

ShadingPoint make_shading_point(Vec3 p, Vec3 n, Vec3 ng, Vec3 wo, const Bsdf &bsdf, float offset) {
    return {p, n, ng, wo, bsdf, view_terms(bsdf, n, wo), offset};
}

ShadingPoint make_shading_point(const GatherPoints &gather, const Materials &materials, size_t i) {
    const Vec3 p = gather.pos(i);
    const float error = std::max(gather.error.empty() ? 0.f : gather.error[i], max_component(vabs(p)));
    ShadingPoint sp = make_shading_point(p, gather.n(i), gather.ng(i), gather.view(i),
                                         make_bsdf(materials, gather.material[i]), ray_offset(error));
    if (!gather.smooth_normal.empty()) {
        const Vec3 ns = Vec3::load(&gather.smooth_normal[3 * i]);
        sp.bumped = ns.x != sp.n.x || ns.y != sp.n.y || ns.z != sp.n.z;
        sp.ns = ns;
    }
    return sp;
}

BumpShadowing bump_shadowing(const ShadingPoint &sp, Vec3 wi) {
    BumpShadowing s;
    if (!sp.bumped) return s;
    const float cos_ns_i = dot(sp.ns, wi), cos_ns_n = dot(sp.ns, sp.n), cos_n_i = dot(sp.n, wi);
    if (cos_ns_i * cos_ns_n * cos_n_i < 0.f) {
        s.all = 0.f;
        return s;
    }
    const float cos_i = std::fabs(cos_ns_i), cos_d = std::fabs(cos_ns_n);
    if (cos_d >= 1.f || cos_i >= 1.f) return s;
    if (cos_i < 1e-6f) {
        s.diffuse = 0.f;
        return s;
    }
    const float tan2_d = 1.f / (cos_d * cos_d) - 1.f;
    const float alpha2 = std::clamp(0.125f * tan2_d, 0.f, 1.f);
    const float lambda = 0.5f * (std::sqrt(1.f + alpha2 * std::max(1.f / (cos_i * cos_i) - 1.f, 0.f)) - 1.f);
    s.diffuse = 1.f / (1.f + lambda);
    return s;
}

float ggx_d(float cos_h, float alpha) {
    float a2 = alpha * alpha;
    float c2 = cos_h * cos_h;
    float t = c2 * (a2 - 1.f) + 1.f;
    return a2 / (kPi * t * t);
}

Vec3 dielectric_fresnel(const Bsdf &b, float cos_d) {
    const float f0 = b.dielectric_f0_real;
    const float s = std::clamp((fresnel_dielectric(cos_d, b.eta) - f0) / (1.f - f0), 0.f, 1.f);
    return b.dielectric_f0 + (Vec3{1.f, 1.f, 1.f} - b.dielectric_f0) * s;
}

static bool same(Vec3 a, Vec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

Vec3 eval_bsdf_cos(const ShadingPoint &sp, Vec3 wi, float alpha) {
    float cos_i = dot(sp.n, wi);
    if (cos_i <= 0.f) return {};
    const Bsdf &b = sp.bsdf;
    // The view terms of the gather point (a ShadingPoint built by hand gets them here).
    ViewTerms local;
    const ViewTerms *v = &sp.view;
    if (!same(sp.view.wo, sp.wo)) {
        local = view_terms(b, sp.n, sp.wo);
        v = &local;
    }
    const BumpShadowing bump = sp.bumped ? bump_shadowing(sp, wi) : BumpShadowing{};
    if (bump.all == 0.f) return {};
    Vec3 result = v->diffuse * (cos_i * bump.diffuse);
    if (!b.glossy) return result;
    const LobeScales lobes = alpha == b.alpha ? v->lobes
                             : alpha == indirect_alpha(b) ? v->indirect_lobes
                             : lobe_scales(b, std::max(dot(sp.n, sp.wo), kMinCosView), alpha);
    float cos_o = std::max(dot(sp.n, sp.wo), kMinCosView);
    Vec3 h = normalize(sp.wo + wi);
    float cos_h = std::max(dot(sp.n, h), 0.f);
    float cos_d = std::clamp(dot(wi, h), 0.f, 1.f);
    float a2 = alpha * alpha;
    // Height-correlated Smith: G2 / (4 cosθo cosθi) (Heitz 2014, eq. 99).
    float vis = 0.5f / (cos_i * std::sqrt(cos_o * cos_o * (1.f - a2) + a2) +
                        cos_o * std::sqrt(cos_i * cos_i * (1.f - a2) + a2));
    Vec3 fresnel{};
    if (b.dielectric_weight > 0.f) fresnel += dielectric_fresnel(b, cos_d) * lobes.dielectric;
    if (b.metal_weight > 0.f) fresnel += fresnel_f82(cos_d, b.metal_f0, b.metal_b) * lobes.metal;
    return result + fresnel * (ggx_d(cos_h, alpha) * vis * cos_i);
}

// Blender's spot blend: smoothstep((cosθ - cos_half) / ((1 - cos_half)·blend)).
static float cone_factor(float cos_axis, float cone_cos, float cone_smooth) {
    if (cone_cos < -1.5f) return 1.f;
    if (cos_axis <= cone_cos) return 0.f;
    if (cone_smooth <= 0.f) return 1.f;
    float t = std::min((cos_axis - cone_cos) / cone_smooth, 1.f);
    return t * t * (3.f - 2.f * t);
}

LightRecord light_record(const PointLights &lights, size_t i) {
    const int32_t kind = lights.kind[i] | (lights.indirect[i] ? LightRecord::kIndirectBit : 0);
    LightRecord r;
    r.position = lights.pos(i);
    r.direction = lights.dir(i);
    r.intensity = lights.power(i);
    r.kind = kind;
    r.cone_cos = lights.cone_cos[i];
    r.cone_smooth = lights.cone_smooth[i];
    if (lights.kind[i] == kOmni && !lights.footprint.empty()) r.footprint_radius = footprint_radius(lights.footprint[i]);
    if (lights.kind[i] == kOriented) {
        if (!lights.footprint.empty()) r.footprint_radius = footprint_radius(lights.footprint[i]);
        if (lights.bsdf_vpl(i)) {
            r.material = lights.material[i];
            r.incoming = Vec3::load(&lights.incoming[3 * i]);
        }
        if (!lights.spread.empty() && lights.spread[i] > 0.f) {
            r.spread_tan = lights.spread[i];
            r.spread_norm = spread_normalization(r.spread_tan);
        }
    }
    return r;
}

float spread_normalization(float tan_half_spread) {
    const double a = std::atan(double(tan_half_spread));
    return float(a > 0.05 ? 1.0 / (double(tan_half_spread) - a) : 3.0 / (a * a * a));
}

ShadingPoint vpl_shading_point(const LightRecord &light, const Materials &materials) {
    return make_shading_point(light.position, light.direction, light.direction, light.incoming,
                              make_bsdf(materials, light.material));
}

Vec3 vpl_emission(const ShadingPoint &vpl, Vec3 w) { return eval_bsdf_cos(vpl, w, indirect_alpha(vpl.bsdf)); }

float vpl_emission_bound(const ShadingPoint &vpl) {
    // A box holding the origin holds every direction: material_bound is then its bound over
    // the sphere, for both lobes it knows (the material's and the indirect one).
    const float big = 1.f;
    Vec3 m = material_bound(make_bound_point(vpl), {-big, -big, -big}, {big, big, big});
    return max_component(m) * float(kBoundSlack);
}

// Oriented lights' geometric term at offset `to_light` (light − point, length d), and the
// direction the receiver's BSDF sees it from: a BSDF VPL's emission/d² (RGB); a footprint's
// disc (footprint.h); a cosine point's cosθe/d². Points are clamped (a VPL's clamp), discs
// need none. False when it cannot light the point.
static bool oriented_geometric(const LightRecord &light, const ShadingOptions &options, Vec3 to_light,
                               float d2, Vec3 *wi, Vec3 *geometric, LightSample *out) {
    const float d = std::sqrt(d2);
    *wi = to_light / d;
    const float cos_axis = -dot(light.direction, *wi);
    if (cos_axis <= 0.f) return false;
    float cone = cone_factor(cos_axis, light.cone_cos, light.cone_smooth);
    if (light.spread_tan > 0.f) {
        cone *= spread_attenuation(-*wi, light.direction, light.spread_tan, light.spread_norm);
        if (!(cone > 0.f)) return false;
    }
    if (light.material >= 0) {
        if (options.materials == nullptr) throw std::logic_error("evaluate_light: a BSDF VPL without materials");
        *geometric = vpl_emission(vpl_shading_point(light, *options.materials), -*wi) * (cone / d2);
    } else if (light.footprint_radius > 0.f && d2 < kFootprintFarField * kFootprintFarField *
                                                       light.footprint_radius * light.footprint_radius) {
        Vec3 v = disc_vector_irradiance(-to_light, light.direction, light.footprint_radius);
        float g = length(v);
        if (!(g > 0.f)) return false;
        *wi = v / g;
        *geometric = Vec3{1.f, 1.f, 1.f} * (g * cone);
        return true;
    } else {
        *geometric = Vec3{1.f, 1.f, 1.f} * (cos_axis * cone / d2);
        if (light.footprint_radius > 0.f) return true;  // a far disc: its point, never clamped
    }
    const float g_max = max_component(*geometric);
    if (options.clamp > 0.f && g_max > options.clamp) {
        out->clamped = true;
        out->unclamped_scale = g_max / options.clamp;
        *geometric = *geometric * (options.clamp / g_max);
    }
    return true;
}

bool evaluate_light(const LightRecord &light, const ShadingPoint &sp, const ShadingOptions &options,
                    LightSample *out) {
    Vec3 intensity = light.intensity;
    const int32_t kind = light.kind & ~LightRecord::kIndirectBit;
    const bool indirect = (light.kind & LightRecord::kIndirectBit) != 0;
    Vec3 wi, ray_dir, geometric;
    out->clamped = false;
    out->unclamped_scale = 1.f;
    if (kind == kDirectional) {
        wi = ray_dir = light.direction;
        geometric = {1.f, 1.f, 1.f};
    } else {
        Vec3 to_light = light.position - sp.p;
        float d2 = length_squared(to_light);
        if (!(d2 > 0.f)) return false;
        float d = std::sqrt(d2);
        ray_dir = to_light / d;
        if (kind == kOriented) {
            if (!oriented_geometric(light, options, to_light, d2, &wi, &geometric, out)) return false;
        } else {
            // Soft Falloff (footprint_radius s > 0): Cycles' disc of radius s facing the receiver,
            // on whose axis the receiver always is: irradiance I/(d² + s²) (footprint.h's V at
            // ρ = 0), ≤ the point's 1/d², so the light tree's point bounds hold.
            wi = ray_dir;
            const float s2 = light.footprint_radius * light.footprint_radius;
            geometric = Vec3{1.f, 1.f, 1.f} * (cone_factor(-dot(light.direction, wi), light.cone_cos, light.cone_smooth) / (d2 + s2));
        }
    }
    if (!(max_component(geometric) > 0.f) || dot(sp.ng, wi) <= 0.f || dot(sp.ng, ray_dir) <= 0.f) return false;
    Vec3 f = eval_bsdf_cos(sp, wi, indirect ? indirect_alpha(sp.bsdf) : sp.bsdf.alpha);
    Vec3 value = f * intensity * geometric;
    // A light at (numerically) zero distance would give Inf: it is dropped, never written.
    if (!(max_component(value) > 0.f) || !std::isfinite(max_component(value))) return false;
    out->value = value;
    if (kind == kDirectional) {
        out->origin = sp.p + sp.ng * sp.offset;
        out->dir = ray_dir;
        out->tmax = options.far;
        return true;
    }
    return shadow_segment(sp.p, sp.ng, sp.offset, light.position, &out->origin, &out->dir, &out->tmax);
}

}  // namespace manyl
