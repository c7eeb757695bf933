// Lightcuts cut selection (Walter et al. 2005, sec. 3): per gather point, start from the
// roots of the light trees and keep refining the cluster with the largest error bound until it
// is below threshold × the current estimate of the point's total, or the cut reaches max_cut.
//
// A cluster's estimate. Walter's estimate of a cluster is its representative's M·G·V times the
// cluster's intensity (estimate_depth 0). With estimate_depth k, a cluster is estimated from
// its *frontier*: its descendants k levels down (or leaves, where the tree is shallower), each
// with its own representative, M·G·V and intensity. The frontier's representatives are a
// stratified sample of the cluster (one per sub-cluster) instead of one light, so the error of
// the geometric term and of visibility inside a cluster falls, at up to 2^k shadow rays per
// refinement instead of one, while the cut — the heap, the bounds, the stopping rule — stays
// the paper's: the cluster's error bound bounds this estimate too (each frontier node's
// estimate is at most its intensity × the cluster's M·G bound, so the sum is at most the
// cluster's bound, and so is the truth). A frontier node that is a leaf is its own
// representative, so its part of the estimate is exact: the bound the cut uses counts only the
// intensity of the frontier nodes that are not leaves (Frontier::inexact), and a cluster whose
// frontier is all leaves has bound 0 and is never refined. A frontier node that keeps a representative of the
// parent's frontier reuses its shadow ray, as, in the paper, the child that keeps its parent's
// representative does. A cluster whose bound is 0 reaches the point with no light: no rays.
//
// Rounds. Visibility comes through the batched protocol (ray_client.h); the heap, the rays in
// flight, the rounds and the stop test are the refinement engine's (refine.h), shared with
// mdlc: in one round a point refines step after step counting its in-flight representatives
// as visible, which refines exactly the clusters one step per round would (test04c).
//
// A shared cut (pixel rule, `groups`: a pixel's camera samples; issue 13's anti-aliasing). The
// gather points of a group share one cut: the first stage chooses it once, at the group's first
// point (its leader), and the second stage evaluates it at every member's own gather point with
// its own fresh representatives. Given the cut, each member's estimate is unbiased (any cut with
// fresh draws is), so sharing cannot bias the pixel. A member estimates a cluster from its
// frontier at estimate_depth D as one point does, its leaves exactly (a ray each: only the
// leader's first-stage values are known), but with fewer draws for the rest: per node of the
// cluster's frontier at `member_depth` d, one light of its descendants at D that are not leaves,
// the descendant drawn ∝ its bound. With n members and n · 2^d ≥ 2^D, the mean of the n
// estimates has the deviation bound the first stage stopped on (where the members' bounds are the
// leader's): a node's parts at D have bounds b_j summing to its b, so (Σ b_j / 2)² ≤ 2^(D−d) ·
// Σ (b_j / 2)², and n members divide the variance by n. At n = 4, d = 0: one ray a member per
// cluster besides its leaves, the rays of one point at D = 2. Each member draws its own numbers
// (independent of the others': a stratum per member measured worse). Where a member's own bounds differ (it sees a
// light close up that the leader saw from afar, or lies on another surface: a pixel over an
// edge), it refines the cut further by its own bounds, with no rays (so the refinement is the
// same whatever is drawn): it splits its largest deviation bound until its Σσ² is within the
// leader's final Σσ², or its cut reaches max_cut. Each member's estimate then has at most the
// variance the leader's stop accepted, and the mean of n members 1/n of it: the error falls with
// samples. Without that, a member on another surface kept the leader's coarse clusters: one
// pixel's relative error 66 % at 4 spp on test10's Cornell box, the image's relative RMSE
// 0.67 % against 0.42 % at 1 spp (a fixed split into ≤ 16 pieces per cluster had fixed only
// tests/core/test_shared_cut.py's scene).
#pragma once

#include <string>
#include <vector>

#include "method_result.h"
#include "ray_client.h"
#include "light_tree.h"
#include "refine.h"

namespace manyl {

/// The user's settings of lightcuts.
struct LightcutsSettings {
    float relative_threshold = 0.02f;  ///< largest cluster error / estimated total (Weber's law)
    uint32_t max_cut = 1000;           ///< largest cut per gather point
    uint32_t estimate_depth = 2;       ///< a cluster is estimated from its descendants this deep
    uint32_t steps_per_round = 32;     ///< most refinement steps of a point in one round
    uint32_t active_points = 32;       ///< points refined at once (their cuts stay in the cache)
    ErrorRule error_rule = ErrorRule::kCluster;
    /// Pixel rule: the multiple of the cut's deviation bound √Σσ² that must stay below
    /// threshold × estimate (σ ≤ bound / 2: Lightcuts::request; 0.6 measured, bench_error).
    float error_z = 0.6f;
    uint64_t seed = 0;                 ///< the pixel rule's fresh representatives
    /// Shared cut: the frontier depth of a member's draws (the header); -1: estimate_depth −
    /// ⌊log2 members⌋.
    int32_t member_depth = -1;
    /// Pixel rule: the first stage traces its representatives' shadow rays while the cut holds
    /// fewer clusters than this; a later one takes its parent's visibility (leaves: always traced).
    uint32_t traced_cut = 8;
};

/// Largest estimate_depth: a frontier of at most 4 nodes (depth 2 meets issue 4's accuracy,
/// bench_lightcuts).
constexpr uint32_t kMaxEstimateDepth = Frontier::kDepth;
constexpr uint32_t kMaxFrontier = 1u << kMaxEstimateDepth;

/// The cut's state of a gather point beyond the engine's (refine.h).
struct LightcutsPoint {
    BoundPoint bp;
};

/// One cluster of a lightcut and what its children reuse (one cache line).
struct alignas(64) LightcutsCluster {
    uint32_t node = 0;
    uint8_t tree = 0;
    uint8_t in_flight = 0;    ///< bit j: unit[j] waits for its shadow ray (counted visible)
    uint8_t ray[kMaxFrontier] = {};  ///< in flight: unit[j]'s ray is the cut's ray ray[j] of the round
    uint8_t reaches = 0;      ///< pixel rule: not a leaf, and some of its light may reach the point
    uint8_t untraced = 0;     ///< pixel rule: unit[0]'s visibility is its parent's, not its own ray's
    float estimate = 0.f;     ///< luminance of Σ unit[j] × intensity of frontier node j
    Vec3 unit[kMaxFrontier];  ///< M·G·V per unit intensity of frontier node j's representative
};
static_assert(sizeof(LightcutsCluster) == 64, "a cluster is one cache line");

class Lightcuts final : public RefineEngine<Lightcuts, LightcutsCluster, LightcutsPoint> {
public:
    /// `groups`: a key per gather point (a pixel, or a specular path). The pixel rule draws a
    /// point's fresh representatives from the stream of (its key, its rank among its key's points
    /// in gather order), so that a point draws the same lights whatever tile it is shaded in
    /// (empty: the stream of its index). `share_groups` (pixel rule only): the points of one key
    /// share a cut (the header), the first of them chooses it; else every point has its own.
    Lightcuts(const LightForest &forest, const GatherPoints &gather, const Materials &materials,
              const ShadingOptions &options, LightcutsSettings settings, const std::vector<int64_t> &groups = {},
              bool share_groups = true);
    const MethodResult &result() const { return result_; }
    /// Nodes in each gather point's final cut (0 until the point is finished).
    const std::vector<uint32_t> &cut_size() const { return cut_size_; }
    /// Per gather point, the luminance of the first stage's estimate when its cut stopped.
    const std::vector<float> &cut_estimate() const { return cut_estimate_; }
    /// Per gather point, the luminance of the cut's deviation bound √Σσ² (pixel rule; 0 otherwise).
    const std::vector<float> &cut_deviation() const { return cut_deviation_; }
    /// How many cuts were chosen (the groups; the gather points without `groups`).
    size_t cuts() const { return cuts_.size(); }
    /// The frontier depth a member of a group of `members` points draws from (the header).
    uint32_t member_depth(uint32_t members) const;

private:
    friend class RefineEngine<Lightcuts, LightcutsCluster, LightcutsPoint>;
    using Cluster = LightcutsCluster;
    using Point = Cut;
    /// The frontier of `node` at estimate_depth: the tree's table at its depth, else `scratch`.
    const Frontier &frontier(const LightTree &t, uint32_t node, Frontier *scratch) const;
    /// Put `node` into slot `slot` of point g's cut: its bound, its frontier's representatives
    /// (those of the parent's frontier reused, the others evaluated and, when they can
    /// contribute, given a shadow ray). Returns its heap entry.
    /// Sets bit kp of *claimed for every parent frontier entry kp it reuses.
    HeapEntry request(Point &pt, uint32_t g, uint32_t tree, uint32_t node, uint32_t slot, const Cluster *parent,
                      const Frontier *parent_frontier, uint32_t *claimed, RayBatch &rays);
    // The engine's hooks (refine.h).
    void start(Point &pt, uint32_t g, RayBatch &rays);
    float threshold(const Point &) const { return settings_.relative_threshold; }
    uint32_t max_cut(const Point &) const { return settings_.max_cut; }
    size_t rays_per_step() const { return size_t(2) << choose_depth_; }
    void prefetch_split(const Point &pt, const Cluster &top) const;
    void split(Point &pt, uint32_t g, const Cluster &top, uint32_t top_slot, RayBatch &rays);
    /// Pixel rule, second stage: rays for fresh representatives of the chosen cut's frontier
    /// nodes that are not leaves; finishes the point once all are out.
    void evaluate(uint32_t k, RayBatch &rays, size_t capacity);
    /// evaluate() of a cut of one point at estimate_depth 0: its draws in chunks, each chunk's
    /// lights loaded before they are evaluated.
    void evaluate_one(uint32_t k, RayBatch &rays, size_t capacity);
    /// Fresh representatives of node `node` of tree `tree` at gather point g (bound point bp):
    /// one light per node of its frontier at `depth`, numbers draw + i of g's stream. At the
    /// leader (`chosen`, `known`: its first-stage frontier and values) those are reused.
    void evaluate_at(uint32_t g, const BoundPoint &bp, uint32_t tree, uint32_t node, uint32_t depth, uint64_t draw,
                     const Frontier *chosen, const Vec3 *known, RayBatch &rays);
    /// A shared cut's member g: cut k refined by g's own bounds (the header) into member_cut_.
    void refine_member(uint32_t k, uint32_t g);
    /// Σσ² of cluster `node` (`unit`: its M·G bound per unit intensity) from its frontier at
    /// estimate_depth, σ_j ≤ b_j / 2 for the frontier nodes that are not leaves.
    double frontier_variance(const LightTree &t, uint32_t node, Vec3 unit) const;
    /// A member's deviation bound of `node` at bp (as the first stage's); 0: no light of it reaches bp.
    double member_sigma(const BoundPoint &bp, const LightTree &t, uint32_t node) const;
    /// One light of the cut's estimate at g: a ray for it (the value reused where `chosen`,
    /// the leader's first-stage frontier with values `known`, holds it).
    void add_light(uint32_t g, const BoundPoint &bp, const LightTree &t, uint32_t leaf, double weight,
                   const Frontier *chosen, const Vec3 *known, RayBatch &rays);
    void finish(uint32_t k);
    void add_fresh(uint32_t g, const FreshRay &fr);
    void count_rays(size_t count) { result_.shadow_rays += count; }
    void prefetch_ahead(size_t cursor, const std::vector<uint32_t> &open) const;

    const LightForest &forest_;
    Materials materials_;  ///< a copy: BSDF VPLs read it while the method is driven
    ShadingOptions options_;
    LightcutsSettings settings_;
    uint32_t choose_depth_ = 0;  ///< the frontier depth of the first stage's estimate
    /// The gather points of cut k: members_[group_begin_[k] … group_begin_[k + 1]), its leader first.
    std::vector<uint32_t> group_begin_, members_;
    std::vector<uint64_t> stream_;        ///< per gather point, the key of its fresh draws
    std::vector<BoundPoint> member_bp_;   ///< per gather point (shared cuts only; the leader's is the cut's)
    /// A shared cut's member being evaluated: its cut (tree, node), its rank and the next entry.
    struct MemberCut {
        uint32_t rank = 0, next = 0;
        std::vector<std::pair<uint8_t, uint32_t>> nodes;
    };
    std::vector<MemberCut> member_cut_;   ///< per cut (shared cuts only; emptied when it finishes)
    std::vector<uint32_t> cut_size_;
    std::vector<float> cut_estimate_, cut_deviation_;
    MethodResult result_;
};

}  // namespace manyl
