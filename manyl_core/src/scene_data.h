// The arrays every method reads: point lights, gather points, materials (docs/DESIGN.md, pipeline).
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "vec.h"

namespace manyl {

/// Kinds of point light; each kind gets its own light tree (Walter 2005, sec. 4.1).
enum LightKind : int32_t { kOmni = 0, kOriented = 1, kDirectional = 2 };
constexpr int kLightKinds = 3;

/// `kind` as a LightKind; std::invalid_argument (Python: ValueError) unless 0, 1 or 2.
inline LightKind checked_light_kind(int kind) {
    if (kind < 0 || kind >= kLightKinds)
        throw std::invalid_argument("light kind " + std::to_string(kind) + " is not 0, 1 or 2");
    return LightKind(kind);
}

/// Point lights as flat arrays (structure of arrays), owned by the core.
///  - omni: isotropic radiant intensity `intensity` (W/sr) at `position`, optionally limited
///    to a cone around `direction` (spot lights, Blender's smoothstep blend);
///  - oriented: a cosine emitter at `position` facing `direction`, radiant intensity
///    `intensity`·max(0, cos) (area-light and emissive samples, VPLs);
///  - directional: irradiance `intensity` (W/m²) arriving from unit vector `direction`.
/// `indirect` marks VPLs, whose light goes into the Indirect pass.
/// Oriented lights may carry two more things (footprint.h, shading.h):
///  - `footprint` > 0: the area (scene units²) of the patch the sample stands for (area-light
///    and emissive samples: area / samples); it is then evaluated as a Lambertian disc of that
///    area, which stays finite near surfaces and converges to the point far away;
///  - `material` ≥ 0: a BSDF VPL, light of flux `intensity` that arrived from `incoming` and
///    leaves towards ω with radiant intensity intensity·f(incoming, ω)·cosθω of that material
///    (`emission_max` bounds that factor over ω for the light tree); -1: a cosine emitter;
///  - `spread` > 0: tan a of Blender's area-light spread (half angle a), Cycles' soft-box
///    profile on the cosine emission, max(0, tan a − tanθ)·spread_normalization(a) (shading.h).
/// An omni light's `footprint` > 0 is Blender's Soft Falloff (Cycles' point light that is not a
/// sphere): a disc of that area πs² facing each receiver, whose irradiance there is
/// I·cosθ/(d² + s²), finite at any distance (shading.cpp, evaluate_light).
struct PointLights {
    std::vector<float> position;   // N×3
    std::vector<float> direction;  // N×3
    std::vector<float> intensity;  // N×3 RGB
    std::vector<int32_t> kind;     // N
    std::vector<float> cone_cos;   // N: cosine of the cone's half angle (-2: no cone)
    std::vector<float> cone_smooth;// N: Blender's blend width in cosine units (0: hard edge)
    std::vector<uint8_t> indirect; // N
    std::vector<float> footprint;  // N: patch area (0: a point); omni: its soft-falloff disc's
    std::vector<int32_t> material; // N: BSDF VPL material (-1: cosine emitter)
    std::vector<float> incoming;   // N×3: BSDF VPL: unit direction back to where its light came from
    std::vector<float> emission_max;  // N: bound of a BSDF VPL's f·cos over directions (1 otherwise)
    std::vector<float> spread;     // N: oriented: tan of the spread's half angle (0: none); empty: all 0

    size_t size() const { return kind.size(); }
    Vec3 pos(size_t i) const { return Vec3::load(&position[3 * i]); }
    Vec3 dir(size_t i) const { return Vec3::load(&direction[3 * i]); }
    /// Whether light i has a cone (a spot: cone_cos ≥ -1; -2 means none).
    bool spot(size_t i) const { return cone_cos[i] >= -1.f; }
    /// Whether light i is a BSDF VPL (a material index ≥ 0; oriented lights only, make_point_lights).
    bool bsdf_vpl(size_t i) const { return !material.empty() && material[i] >= 0; }
    Vec3 power(size_t i) const { return Vec3::load(&intensity[3 * i]); }
};

/// Gather points of one tile: where the camera rays hit, facing the viewer.
struct GatherPoints {
    std::vector<float> position;    // M×3
    std::vector<float> normal;      // M×3 shading normal, on the viewer's side
    std::vector<float> geo_normal;  // M×3 geometric normal, on the viewer's side
    std::vector<float> wo;          // M×3 unit direction towards the viewer
    std::vector<int32_t> material;  // M
    std::vector<float> error;       // M rounding-error magnitude of position (rays.h); empty: |position|
    std::vector<float> smooth_normal;  // M×3 the shading normal before bump/normal mapping; empty: none (shading.h)

    size_t size() const { return material.size(); }
    Vec3 pos(size_t i) const { return Vec3::load(&position[3 * i]); }
    Vec3 n(size_t i) const { return Vec3::load(&normal[3 * i]); }
    Vec3 ng(size_t i) const { return Vec3::load(&geo_normal[3 * i]); }
    Vec3 view(size_t i) const { return Vec3::load(&wo[3 * i]); }
};

/// Principled-BSDF parameters per material (see shading.h for the model).
struct Materials {
    std::vector<float> base_color;  // K×3
    std::vector<float> metallic;    // K
    std::vector<float> roughness;   // K
    std::vector<float> ior;         // K: IOR of the specular layer; empty: all 1.5 (Blender's default)
    std::vector<float> specular_ior_level;  // K: Specular IOR Level (0.5: F0 of the IOR; 0: no layer); empty: 0.5
    std::vector<float> specular_tint;       // K×3: tints the layer's F0; the metal's F82 tint; empty: white
    std::vector<uint8_t> multiscatter;  // K: 1 = Multiscatter GGX (Blender's default), 0 = GGX; empty: all 1

    size_t size() const { return metallic.size(); }
};

/// The point lights of the given arrays (N×3 flattened; N = kind.size()), each array checked:
/// its length, finite values, kind 0, 1 or 2, intensity, footprint and emission_max ≥ 0, a BSDF
/// VPL oriented, a spread ≥ 0 and only on an oriented cosine emitter, and a unit direction for
/// oriented and directional lights (their evaluation relies on it). Absent optional arrays take
/// their defaults (footprint 0, material -1, incoming 0, emission_max 1, spread 0). std::invalid_argument naming the array and the light.
PointLights make_point_lights(std::vector<float> position, std::vector<float> direction,
                              std::vector<float> intensity, std::vector<int32_t> kind,
                              std::vector<float> cone_cos, std::vector<float> cone_smooth,
                              std::vector<uint8_t> indirect, std::optional<std::vector<float>> footprint,
                              std::optional<std::vector<int32_t>> material,
                              std::optional<std::vector<float>> incoming,
                              std::optional<std::vector<float>> emission_max,
                              std::optional<std::vector<float>> spread);

/// The gather points of the given arrays (M = material.size()), each checked for its length
/// and finite values; `error` absent: empty (|position| is used), `smooth_normal` absent: empty.
/// std::invalid_argument.
GatherPoints make_gather_points(std::vector<float> position, std::vector<float> normal,
                                std::vector<float> geo_normal, std::vector<float> wo,
                                std::vector<int32_t> material, std::optional<std::vector<float>> error,
                                std::optional<std::vector<float>> smooth_normal);

/// The materials of the given arrays (K = metallic.size() ≥ 1), each checked for its length
/// and finite values; multiscatter ≠ 0 is Multiscatter GGX. std::invalid_argument naming the
/// array.
Materials make_materials(std::vector<float> base_color, std::vector<float> metallic,
                         std::vector<float> roughness, std::vector<float> ior,
                         std::vector<float> specular_ior_level, std::vector<float> specular_tint,
                         const std::vector<float> &multiscatter);

/// The checks every method's constructor runs on its inputs: physical reflectances
/// (base_color, specular_tint ≥ 0, metallic in [0, 1], specular_ior_level ≥ 0, ior > 0,
/// roughness ≥ 0), and each gather point's and BSDF VPL's material one of `materials`.
/// std::invalid_argument naming the material or the point.
void check_materials(const PointLights &lights, const GatherPoints &gather, const Materials &materials);

/// Settings shared by every method's light evaluation.
struct ShadingOptions {
    float clamp = 0.f;      ///< bound on cos/d² of oriented point lights (VPLs; 1/area units); 0 = off
    float far = 1e30f;      ///< tmax of shadow rays towards directional lights
    const Materials *materials = nullptr;  ///< the BSDF VPLs' materials (set by each method)
};

}  // namespace manyl
