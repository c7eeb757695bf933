#include "mrcs.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace manyl {

static double seconds_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

Mrcs::Mrcs(const PointLights &lights, const GatherPoints &gather, const Materials &materials,
           const ShadingOptions &options, std::vector<uint32_t> rows, size_t columns, uint64_t seed)
    : lights_(lights), gather_(gather), materials_(materials), options_(options),
      rows_(std::move(rows)), columns_(columns), seed_(seed),
      reduced_(rows_.size(), lights.size()), row_reach_(lights.size(), 0), result_(gather.size()) {
    check_materials(lights, gather, materials);
    options_.materials = &materials_;
    if (rows_.empty()) throw std::invalid_argument("Mrcs: at least one row is required");
    for (size_t k = 0; k < rows_.size(); ++k)
        if (rows_[k] >= gather.size())
            throw std::invalid_argument("Mrcs: row " + std::to_string(k) + " is gather point " +
                                        std::to_string(rows_[k]) + ", but there are only " +
                                        std::to_string(gather.size()));
    if (columns_ == 0) throw std::invalid_argument("Mrcs: columns must be at least 1");
}

size_t Mrcs::fill_rays(float *origins, float *directions, float *tmax, size_t capacity) {
    if (!row_pending_.empty() || !column_pending_.empty())
        throw std::logic_error("Mrcs: fill_rays called twice without submit");
    if (!started_) {
        started_ = true;
        phase_start_ = std::chrono::steady_clock::now();
    }
    if (phase_ == Phase::kRows) {
        if (size_t n = fill_row_rays(origins, directions, tmax, capacity)) return n;
        finish_rows();
    }
    if (phase_ == Phase::kColumns) {
        if (size_t n = fill_column_rays(origins, directions, tmax, capacity)) return n;
        times_.columns = seconds_since(phase_start_);
        phase_ = Phase::kDone;
    }
    return 0;
}

// Rows: every light at every sampled gather point (Hašan 2007, sec. 3, "row sampling").
size_t Mrcs::fill_row_rays(float *origins, float *directions, float *tmax, size_t capacity) {
    size_t n = 0;
    const size_t num_lights = lights_.size();
    LightSample sample;
    while (next_gather_ < rows_.size() && n < capacity) {
        ShadingPoint sp = make_shading_point(gather_, materials_, rows_[next_gather_]);
        for (; next_light_ < num_lights && n < capacity; ++next_light_) {
            if (!evaluate_light(lights_, next_light_, sp, options_, &sample)) continue;
            ++row_reach_[next_light_];
            sample.store_ray(origins, directions, tmax, n);
            row_pending_.push_back({uint32_t(next_light_), uint32_t(next_gather_),
                                    luminance(sample.value)});
            ++n;
        }
        if (next_light_ == num_lights) {
            next_light_ = 0;
            ++next_gather_;
        }
    }
    return n;
}

namespace {

/// Columns kept for the `zero` lights that reached no sampled row, out of `columns`: their share
/// of the lights, at least one, and at least one left for the `reached` others.
size_t zero_column_budget(size_t columns, size_t reached, size_t zero) {
    if (zero == 0) return 0;
    size_t budget = size_t(std::llround(double(columns) * double(zero) / double(zero + reached)));
    budget = std::clamp<size_t>(budget, 1, zero);
    if (reached > 0) budget = std::min(budget, columns - 1);
    return budget;
}

uint32_t morton3(uint32_t x, uint32_t y, uint32_t z) {
    auto spread = [](uint32_t v) {
        v &= 0x3ff;
        v = (v | (v << 16)) & 0x030000ff;
        v = (v | (v << 8)) & 0x0300f00f;
        v = (v | (v << 4)) & 0x030c30c3;
        return (v | (v << 2)) & 0x09249249;
    };
    return spread(x) | (spread(y) << 1) | (spread(z) << 2);
}

/// The lights whose reduced column is zero (they reached no sampled row) would get weight 0,
/// the paper's bias: a spot or a narrow-spread light that lights pixels between the rows is
/// lost. They keep `budget` clusters instead: in Morton order of their positions (directions
/// for directional lights), cut into runs of equal count, one representative per run drawn
/// ∝ the luminance of its intensity with weight Σ_run / its own — E[weight · column] is the
/// run's sum, unbiased as the paper's estimator is for the lights the rows see.
std::vector<Representative> keep_zero_columns(const PointLights &lights, const Clustering &c, size_t budget,
                                              const std::vector<uint8_t> &exact, Rng &rng) {
    std::vector<uint32_t> zero;
    for (size_t j = 0; j < c.cluster_of.size(); ++j)
        if (c.cluster_of[j] == Clustering::kZeroCluster && !exact[j] && luminance(lights.power(j)) > 0.f)
            zero.push_back(uint32_t(j));
    if (zero.empty() || budget == 0) return {};
    auto key = [&](uint32_t j) { return lights.kind[j] == kDirectional ? lights.dir(j) : lights.pos(j); };
    Vec3 lo = key(zero[0]), hi = lo;
    for (uint32_t j : zero) lo = vmin(lo, key(j)), hi = vmax(hi, key(j));
    const Vec3 extent = vmax(hi - lo, Vec3{1e-30f, 1e-30f, 1e-30f});
    auto cell = [](float offset, float size) { return uint32_t(std::clamp(offset / size, 0.f, 1.f) * 1023.f); };
    std::vector<std::pair<uint32_t, uint32_t>> order;
    order.reserve(zero.size());
    for (uint32_t j : zero) {
        const Vec3 d = key(j) - lo;
        order.push_back({morton3(cell(d.x, extent.x), cell(d.y, extent.y), cell(d.z, extent.z)), j});
    }
    std::sort(order.begin(), order.end());
    const size_t k = std::min(budget, order.size());
    std::vector<Representative> reps;
    for (size_t r = 0; r < k; ++r) {
        const size_t begin = r * order.size() / k, end = (r + 1) * order.size() / k;
        double total = 0.0;
        for (size_t i = begin; i < end; ++i) total += luminance(lights.power(order[i].second));
        double u = rng.uniform() * total, acc = 0.0;
        uint32_t pick = order[end - 1].second;
        for (size_t i = begin; i < end; ++i) {
            acc += luminance(lights.power(order[i].second));
            if (u < acc) {
                pick = order[i].second;
                break;
            }
        }
        reps.push_back({pick, float(total / luminance(lights.power(pick)))});
    }
    return reps;
}

}  // namespace

// Clustering and representatives, between the two phases (Hašan 2007, sec. 4 and 3).
void Mrcs::finish_rows() {
    times_.rows = seconds_since(phase_start_);
    auto t0 = std::chrono::steady_clock::now();
    const size_t num_lights = lights_.size();
    if (columns_ >= num_lights) {
        // Every light its own cluster of weight 1, zero columns included: the exhaustive sum.
        std::vector<double> norms = column_norms(reduced_);
        clustering_.cluster_of.resize(num_lights);
        std::iota(clustering_.cluster_of.begin(), clustering_.cluster_of.end(), 0);
        clustering_.count = num_lights;
        clustering_.zero_columns = size_t(std::count(norms.begin(), norms.end(), 0.0));
        reps_.resize(num_lights);
        for (size_t j = 0; j < num_lights; ++j) reps_[j] = {uint32_t(j), 1.f};
    } else {
        const std::vector<double> norms = column_norms(reduced_);
        const size_t zero = size_t(std::count(norms.begin(), norms.end(), 0.0));
        // Sparse lights, fewest reached rows first: their own exact columns within the ray and
        // evaluation budgets (mrcs.h); the other zero columns share the kept runs.
        std::vector<uint8_t> exact(num_lights, 0);
        std::vector<Representative> exact_reps;
        const double own = (double(rows_.size()) * double(num_lights) + double(columns_) * double(gather_.size())) /
                           double(std::max<size_t>(gather_.size(), 1));  // MRCS's evaluations, in columns
        const double max_exact = kUnreachedEvaluations * own, max_sparse = kSparseEvaluations * own;
        std::vector<uint32_t> by_reach(num_lights);
        std::iota(by_reach.begin(), by_reach.end(), 0u);
        std::stable_sort(by_reach.begin(), by_reach.end(),
                         [&](uint32_t a, uint32_t b) { return row_reach_[a] < row_reach_[b]; });
        // Σ (k + 1)·gather/rows ≤ kSparseRays·(rows·lights + columns·gather), in units of gather/rows.
        const double rows_n = double(rows_.size()), gather_n = double(std::max<size_t>(gather_.size(), 1));
        const double ray_budget =
            kSparseRays * (rows_n * double(num_lights) + double(columns_) * gather_n) * rows_n / gather_n;
        double rays = 0.0;
        size_t sparse = 0;  // exact lights beyond kSparseRows
        for (uint32_t j : by_reach) {
            if (double(exact_reps.size()) >= max_exact) break;
            const uint32_t reach = row_reach_[j];
            if (reach > kSparseRows &&
                (double(reach) > kSparseShare * double(rows_.size()) || rays + reach + 1.0 > ray_budget ||
                 double(sparse) >= max_sparse))
                break;
            if (!(luminance(lights_.power(j)) > 0.f)) continue;
            exact[j] = 1;
            exact_reps.push_back({uint32_t(j), 1.f});
            rays += reach + 1.0;
            sparse += reach > kSparseRows;
        }
        size_t exact_zero = 0;
        for (size_t j = 0; j < num_lights; ++j) {
            if (!exact[j]) continue;
            exact_zero += norms[j] == 0.0;
            std::fill_n(reduced_.reduced_column(j), rows_.size(), 0.f);  // out of the clustering
        }
        const size_t reached = num_lights - zero - (exact_reps.size() - exact_zero);
        const size_t budget = zero_column_budget(columns_, reached, zero - exact_zero);
        clustering_ = cluster_columns(reduced_, columns_ - budget, seed_);
        Rng rng(seed_ ^ 0x5eed5eed5eed5eedull);
        reps_ = pick_representatives(reduced_, clustering_, rng);
        std::vector<Representative> kept = keep_zero_columns(lights_, clustering_, budget, exact, rng);
        clustering_.zero_clusters = kept.size();
        clustering_.unreached_exact = exact_reps.size();
        reps_.insert(reps_.end(), kept.begin(), kept.end());
        reps_.insert(reps_.end(), exact_reps.begin(), exact_reps.end());
    }
    times_.clustering = seconds_since(t0);
    phase_ = Phase::kColumns;
    next_gather_ = next_light_ = 0;
    phase_start_ = std::chrono::steady_clock::now();
}

// Columns: every gather point for every representative, weighted (Hašan 2007, sec. 3).
size_t Mrcs::fill_column_rays(float *origins, float *directions, float *tmax, size_t capacity) {
    size_t n = 0;
    LightSample sample;
    while (next_gather_ < gather_.size() && n < capacity) {
        ShadingPoint sp = make_shading_point(gather_, materials_, next_gather_);
        for (; next_light_ < reps_.size() && n < capacity; ++next_light_) {
            const Representative &rep = reps_[next_light_];
            if (!evaluate_light(lights_, rep.light, sp, options_, &sample)) continue;
            sample.store_ray(origins, directions, tmax, n);
            float removed = sample.clamped
                                ? luminance(sample.value) * (sample.unclamped_scale - 1.f) * rep.weight
                                : 0.f;
            // The whole weight goes to the representative's pass: E[direct] = Σ direct columns.
            column_pending_.push_back({uint32_t(next_gather_), lights_.indirect[rep.light] != 0,
                                       sample.value * rep.weight, removed});
            ++n;
        }
        if (next_light_ == reps_.size()) {
            next_light_ = 0;
            ++next_gather_;
        }
    }
    return n;
}

void Mrcs::submit(const uint8_t *visible, size_t count) {
    size_t expected = phase_ == Phase::kRows ? row_pending_.size() : column_pending_.size();
    if (count != expected)
        throw std::invalid_argument("Mrcs.submit: expected " + std::to_string(expected) +
                                    " answers, got " + std::to_string(count));
    if (phase_ == Phase::kRows) {
        for (size_t k = 0; k < count; ++k) {
            if (!visible[k]) continue;
            const RowPending &p = row_pending_[k];
            if (!std::isfinite(p.lum))
                throw std::domain_error("Mrcs: light " + std::to_string(p.light) +
                                        " gives a non-finite contribution at row " +
                                        std::to_string(p.row));
            reduced_.reduced_column(p.light)[p.row] = p.lum;
        }
        row_rays_ += count;
        row_pending_.clear();
    } else {
        for (size_t k = 0; k < count; ++k) {
            if (!visible[k]) continue;
            const ColumnPending &p = column_pending_[k];
            result_.add_visible(p.gather, p.value, p.indirect, p.removed);
        }
        column_pending_.clear();
    }
    result_.shadow_rays += count;
}

}  // namespace manyl
