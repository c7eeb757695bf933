#include "lightcuts.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace manyl {

ErrorRule parse_error_rule(const std::string &name) {
    if (name == "pixel") return ErrorRule::kPixel;
    if (name == "cluster") return ErrorRule::kCluster;
    throw std::invalid_argument("unknown error rule '" + name + "' (one of: pixel, cluster)");
}

Lightcuts::Lightcuts(const LightForest &forest, const GatherPoints &gather, const Materials &materials,
                     const ShadingOptions &options, LightcutsSettings settings)
    : RefineEngine({settings.relative_threshold, settings.max_cut, settings.steps_per_round, settings.active_points,
                    settings.error_rule, settings.error_z}),
      forest_(forest), materials_(materials), options_(options), settings_(settings), result_(gather.size()) {
    check_materials(forest, gather, materials);
    options_.materials = &materials_;
    if (!(settings.relative_threshold >= 0.f && settings.relative_threshold < 1.f))
        throw std::invalid_argument("Lightcuts: threshold must be in [0, 1), got " +
                                    std::to_string(settings.relative_threshold));
    if (settings.max_cut < 1) throw std::invalid_argument("Lightcuts: max_cut must be at least 1");
    if (settings.estimate_depth > kMaxEstimateDepth)
        throw std::invalid_argument("Lightcuts: estimate_depth must be 0 … " + std::to_string(kMaxEstimateDepth) +
                                    ", got " + std::to_string(settings.estimate_depth));
    if (!(settings.error_z > 0.f && std::isfinite(settings.error_z)))
        throw std::invalid_argument("Lightcuts: error_z must be a finite number > 0, got " + std::to_string(settings.error_z));
    if (settings.steps_per_round < 1) throw std::invalid_argument("Lightcuts: steps_per_round must be at least 1");
    if (settings.active_points < 1) throw std::invalid_argument("Lightcuts: active_points must be at least 1");
    // The pixel rule chooses its cut with the paper's one representative per cluster (its
    // estimate only scales the threshold) and spends the frontier on the evaluation; the
    // cluster rule estimates from the frontier while it chooses.
    choose_depth_ = settings.error_rule == ErrorRule::kPixel ? 0u : settings.estimate_depth;
    const size_t m = gather.size();
    set_cuts(m);
    for (size_t g = 0; g < m; ++g) cuts_[g].bp = make_bound_point(make_shading_point(gather, materials, g));
    // The most rays one advance() queues before a refinement step: the frontier of every root
    // (and at least one cluster's evaluation, pixel rule).
    set_min_capacity(std::max(size_t(kLightKinds) << settings.estimate_depth, size_t(kMaxFrontier)), "Lightcuts");
    cut_size_.assign(m, 0);
    cut_estimate_.assign(m, 0.f);
    cut_deviation_.assign(m, 0.f);
}

void Lightcuts::set_keys(std::vector<uint64_t> keys) {
    if (keys.size() != cut_size_.size())
        throw std::invalid_argument("Lightcuts.set_keys: expected " + std::to_string(cut_size_.size()) +
                                    " keys (one per gather point), got " + std::to_string(keys.size()));
    keys_ = std::move(keys);
}

const Frontier &Lightcuts::frontier(const LightTree &t, uint32_t node, Frontier *scratch) const {
    return frontier_at(t, node, choose_depth_, scratch);
}

Lightcuts::HeapEntry Lightcuts::request(Point &pt, uint32_t g, uint32_t tree, uint32_t node, uint32_t slot,
                                        const Cluster *parent, const Frontier *parent_frontier, uint32_t *claimed,
                                        RayBatch &rays) {
    const LightTree &t = forest_.trees[tree];
    const LightNode &nd = t.nodes[node];
    if (slot == pt.clusters.size()) pt.clusters.emplace_back();
    Cluster &c = pt.clusters[slot];
    c = Cluster{};
    c.node = node;
    c.tree = uint8_t(tree);
    Frontier scratch;
    const Frontier &f = frontier(t, node, &scratch);
    // Which representatives the parent's frontier holds; start loading the others' lights
    // while the bound is computed.
    int32_t known[kMaxFrontier];
    for (uint32_t j = 0; j < f.count; ++j) {
        known[j] = parent_frontier ? parent_frontier->find(f.rep[j]) : -1;
        if (known[j] < 0) __builtin_prefetch(&t.lights[f.rep[j]]);
    }
    // The bound counts only the frontier nodes that are not leaves (the header).
    // The pixel rule's key is the cluster's standard deviation bound: each frontier node that is
    // not a leaf is estimated by one light, a value in [0, b_j], so σ_j ≤ b_j / 2 (the largest
    // deviation of a variable in an interval), and the strata are independent: σ² = Σ σ_j².
    float bound = 0.f;
    bool reaches = nd.leaf();
    if (!nd.leaf()) {
        const Vec3 unit = nd.unit_bound(pt.bp, t.kind, options_);
        reaches = max_component(scale_bound(unit, nd.intensity())) > 0.f;
        if (settings_.error_rule == ErrorRule::kCluster) {
            bound = bound_luminance(scale_bound(unit, f.inexact));
        } else if (reaches) {
            c.reaches = 1;
            Frontier scratch_e;
            const Frontier &fe = frontier_at(t, node, settings_.estimate_depth, &scratch_e);
            double variance = 0.0;
            for (uint32_t j = 0; j < fe.count; ++j)
                if (!((fe.leaf_mask >> j) & 1u)) {
                    const double b = bound_luminance(scale_bound(unit, fe.intensity(j)));
                    variance += 0.25 * b * b;
                }
            bound = add_deviation(pt, std::sqrt(variance));
        }
    }
    // Pixel rule: past traced_cut clusters, a new representative of a cluster that is not a leaf
    // gets no ray; it is counted visible where its parent's representative is (or its ray is in
    // flight). Its value only scales the threshold (the second stage evaluates the cut afresh),
    // and a shadow ray per refinement is what the first stage spent most of its rays on.
    const bool untraced = settings_.error_rule == ErrorRule::kPixel && parent && !nd.leaf() &&
                          pt.heap.size() >= settings_.traced_cut;
    const bool parent_visible = parent && ((parent->in_flight & 1u) || max_component(parent->unit[0]) > 0.f);
    // A cluster whose full bound is 0 holds no light that reaches the point: no rays.
    if (reaches) {
        for (uint32_t j = 0; j < f.count; ++j) {
            const Vec3 intensity = f.intensity(j);
            // A leaf's value is kept (finish): one that would reuse an untraced value is traced.
            if (known[j] >= 0 && parent->untraced && nd.leaf()) known[j] = -1;
            if (known[j] >= 0) {
                const uint32_t kp = uint32_t(known[j]);
                *claimed |= 1u << kp;
                c.unit[j] = parent->unit[kp];
                c.untraced |= parent->untraced;
                if (!(max_component(c.unit[j]) > 0.f)) continue;  // occluded, or cannot contribute
                const float e = float(luminance_of_product(c.unit[j], intensity));
                c.estimate += e;
                if ((parent->in_flight >> kp) & 1u) inherit_ray(pt, c, slot, j, *parent, kp, e);  // its ray now decides this entry
                continue;
            }
            LightSample s;
            if (!evaluate_light(t.lights[f.rep[j]], pt.bp.sp, options_, &s)) continue;
            const float e = float(luminance_of_product(s.value, intensity));
            if (untraced) {
                c.untraced = 1;
                if (!parent_visible) continue;
                c.unit[j] = s.value;
                c.estimate += e;
                continue;
            }
            // Counted as visible until submit says otherwise.
            c.unit[j] = s.value;
            c.estimate += e;
            queue_ray(pt, g, c, slot, j, tree, f.rep[j], e, s, rays);
        }
    }
    pt.estimate += c.estimate;
    return {bound, slot};
}

// Step 1 of the cut (Walter 2005, sec. 3): the coarsest cut, the root of every tree.
void Lightcuts::start(Point &pt, uint32_t g, RayBatch &rays) {
    uint32_t unused = 0;
    for (uint32_t k = 0; k < uint32_t(kLightKinds); ++k)
        if (!forest_.trees[k].empty())
            push_entry(pt.heap, request(pt, g, k, forest_.trees[k].root(), uint32_t(pt.clusters.size()), nullptr,
                                        nullptr, &unused, rays));
}

// Start loading what a split reads next (the children's nodes and frontiers), and what the next
// step probably reads (the cluster of the larger of the top's children).
void Lightcuts::prefetch_split(const Point &pt, const Cluster &top) const {
    const LightTree &t = forest_.trees[top.tree];
    for (int32_t child : t.nodes[top.node].child) {
        __builtin_prefetch(&t.nodes[size_t(child)]);
        __builtin_prefetch(&t.frontiers[size_t(child)]);
    }
    if (pt.heap.size() > 2) __builtin_prefetch(&pt.clusters[pt.heap[pt.heap[1].bound < pt.heap[2].bound ? 2 : 1].slot]);
}

// Step 3: replace the worst cluster by its children; a child's frontier node that keeps a
// representative of the parent's frontier reuses it.
void Lightcuts::split(Point &pt, uint32_t g, const Cluster &top, uint32_t, RayBatch &rays) {
    const LightTree &t = forest_.trees[top.tree];
    const LightNode &pn = t.nodes[top.node];
    Frontier scratch;
    const Frontier &pf = frontier(t, top.node, &scratch);
    uint32_t claimed = 0;
    replace_top(pt.heap, request(pt, g, top.tree, uint32_t(pn.child[0]), first_slot(pt), &top, &pf, &claimed, rays));
    push_entry(pt.heap, request(pt, g, top.tree, uint32_t(pn.child[1]), uint32_t(pt.clusters.size()), &top, &pf,
                                &claimed, rays));
    // A ray in flight whose representative no child kept (a child with bound 0) decides nothing.
    detach_unclaimed(pt, top, pf.count, claimed);
}

// The point's sums from its final cut: every frontier representative's M·G·V × its frontier
// node's intensity, direct and indirect apart.
void Lightcuts::finish(uint32_t g) {
    Point &pt = cuts_[g];
    for (size_t slot = 0; slot < pt.clusters.size(); ++slot) {
        if (slot == pt.free_slot) continue;
        const Cluster &c = pt.clusters[slot];
        const LightTree &t = forest_.trees[c.tree];
        Frontier scratch;
        const Frontier &f = frontier(t, c.node, &scratch);
        // Pixel rule: only a leaf's value is kept; other clusters were evaluated afresh (evaluate()).
        if (settings_.error_rule == ErrorRule::kPixel && !t.nodes[c.node].leaf()) continue;
        for (uint32_t j = 0; j < f.count; ++j) {
            if (!(max_component(c.unit[j]) > 0.f)) continue;
            result_.direct[g].add(c.unit[j] * f.direct[j]);
            result_.indirect[g].add(c.unit[j] * f.indirect[j]);
            LightSample s;
            if (options_.clamp > 0.f && evaluate_light(t.lights[f.rep[j]], pt.bp.sp, options_, &s) &&
                s.unclamped_scale > 1.f) {
                result_.clamped++;
                result_.clamped_energy_removed +=
                    luminance_of_product(c.unit[j], f.intensity(j)) * (s.unclamped_scale - 1.0);
            }
        }
    }
    cut_size_[g] = uint32_t(pt.heap.size());
    cut_estimate_[g] = float(pt.estimate);
    if (settings_.error_rule == ErrorRule::kPixel) cut_deviation_[g] = float(std::sqrt(cut_variance(pt)));
    std::vector<HeapEntry>().swap(pt.heap);
    std::vector<Cluster>().swap(pt.clusters);
    pt.done = true;
}

// The second stage of the pixel rule. The chosen cut's clusters are estimated again, each
// frontier node that is not a leaf by one light drawn ∝ luminance inside it with its own random
// number (Yuksel 2019, "Stochastic Lightcuts", sec. 3: an unbiased estimate of the node), not
// by the tree's representative whose value chose the cut. Given the cut, the estimate is
// unbiased, so stopping early where the first stage happened to read high cannot bias it
// (Kirk & Arvo 1991). Clusters with σ = 0 reach the point with nothing but their leaves.
// The light is drawn by sample_by_bound (refine.h).
void Lightcuts::evaluate(uint32_t g, RayBatch &rays, size_t capacity) {
    Point &pt = cuts_[g];
    for (; pt.fresh_next < pt.heap.size(); ++pt.fresh_next) {
        if (rays.n + kMaxFrontier > capacity) return;  // the rest next round
        const Cluster &c = pt.clusters[pt.heap[pt.fresh_next].slot];
        if (!c.reaches) continue;  // a leaf (finish() adds it) or no light that reaches the point
        const LightTree &t = forest_.trees[c.tree];
        Frontier scratch, scratch_e;
        const Frontier &chosen = frontier(t, c.node, &scratch);  // the first stage's lights, values c.unit
        const Frontier &f = frontier_at(t, c.node, settings_.estimate_depth, &scratch_e);
        uint32_t nodes[kMaxFrontier];
        frontier_nodes(t, c.node, settings_.estimate_depth, nodes);
        for (uint32_t j = 0; j < f.count; ++j) {
            // A leaf is its own light. Otherwise one light drawn by the bounds at this point
            // (sample_by_bound) stands for its node, weighted by 1 / its probability: unbiased
            // per channel and per pass, and within the node's bound.
            uint32_t leaf = nodes[j];
            double weight = 1.0;
            if (!((f.leaf_mask >> j) & 1u))
                leaf = sample_by_bound(pt.bp, t, nodes[j], uniform01(settings_.seed, keys_.empty() ? g : keys_[g], 4ull * pt.fresh_next + j),
                                       options_, &weight);
            if (!(weight > 0.0)) continue;
            const LightNode &light = t.nodes[leaf];
            const bool indirect = max_component(light.intensity_indirect) > 0.f;
            const Vec3 intensity = light.intensity() * float(weight);
            // A light the first stage evaluated: its value (visibility known) is reused.
            const int32_t k = c.untraced ? -1 : chosen.find(leaf);
            if (k >= 0) {
                const Vec3 value = c.unit[k] * intensity;
                result_.add(g, value, indirect);
                LightSample s;
                if (options_.clamp > 0.f && max_component(value) > 0.f &&
                    evaluate_light(t.lights[leaf], pt.bp.sp, options_, &s) && s.unclamped_scale > 1.f) {
                    result_.clamped++;
                    result_.clamped_energy_removed += luminance(value) * (s.unclamped_scale - 1.0);
                }
                continue;
            }
            LightSample s;
            if (!evaluate_light(t.lights[leaf], pt.bp.sp, options_, &s)) continue;
            const Vec3 value = s.value * intensity;
            const float removed = s.unclamped_scale > 1.f ? float(luminance(value) * (s.unclamped_scale - 1.0)) : 0.f;
            queue_fresh(g, s, {value, indirect, removed}, rays);
        }
    }
    finish(g);
}

// Refinement is bound by memory latency: a point's heap, its worst cluster, that cluster's
// node and its children's nodes and frontiers are each a cache miss, and each needs the one
// before. The points of a round are processed in order, so the loads of the points ahead are
// started as a pipeline: the heap of the point 4 places ahead, the worst cluster of the one
// 3 ahead (its heap arrived), its node 2 ahead, the children 1 ahead.
void Lightcuts::prefetch_ahead(size_t cursor, const std::vector<uint32_t> &open) const {
    auto worst = [&](size_t ahead) -> const Cluster * {
        if (cursor + ahead >= open.size()) return nullptr;
        const Point &p = cuts_[open[cursor + ahead]];
        return p.heap.empty() ? nullptr : &p.clusters[p.heap.front().slot];
    };
    if (cursor + 4 < open.size()) {
        const Point &p = cuts_[open[cursor + 4]];
        if (!p.heap.empty()) {
            __builtin_prefetch(p.heap.data());
            __builtin_prefetch(p.heap.data() + 8);
        }
    }
    if (const Cluster *c = worst(3)) __builtin_prefetch(c);
    if (const Cluster *c = worst(2)) __builtin_prefetch(&forest_.trees[c->tree].nodes[c->node]);
    if (const Cluster *c = worst(1)) {
        const LightTree &t = forest_.trees[c->tree];
        const LightNode &n = t.nodes[c->node];
        if (!n.leaf())
            for (int32_t child : n.child) {
                __builtin_prefetch(&t.nodes[size_t(child)]);
                __builtin_prefetch(&t.frontiers[size_t(child)]);
            }
    }
}

void Lightcuts::add_fresh(uint32_t g, const FreshRay &fr) {
    result_.add_visible(g, fr.value, fr.indirect, fr.removed);
}

}  // namespace manyl
