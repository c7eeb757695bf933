// Matrix row-column sampling (Hašan, Pellacini, Bala 2007, "Matrix Row-Column Sampling for the
// Many-Light Problem", SIGGRAPH 2007, https://www.cs.cornell.edu/~mhasan/).
//
// The image is the pixels × lights matrix A times a vector of ones. MRCS samples `rows` rows
// of A (every light at a few gather points, with visibility), clusters the reduced columns ρj
// (light j's contribution to the sampled rows) to minimise Σ_C Σ_{i,j∈C} ‖ρi‖‖ρj‖ − ρi·ρj,
// picks one representative per cluster with probability ∝ ‖ρ‖, renders its full column and
// adds it weighted by Σ_C‖ρ‖ / ‖ρ_rep‖ (an unbiased estimate of the cluster's columns; sec. 3).
//
// Colour handling: the reduced matrix holds the Rec. 709 luminance of each RGB contribution
// (float32, one value per row and light), so clustering compares lights by where and how
// strongly they light the sampled rows, not by their colour. The full columns are rendered in
// RGB, so colour is exact for every representative; lights of different colours sharing a
// cluster add colour noise, not bias. Luminance is positive whenever any channel is, so a zero
// reduced column means the light reached no sampled row in any channel.
//
// Memory: the reduced matrix is lights × rows float32, each column padded to a multiple of 8
// rows: 300 rows (304 stored) × 4 B = 1,216 B per light, 121.6 MB (116 MiB) at 100k lights and
// 1.22 GB (1.13 GiB) at 1M. Clustering adds 8 B (norms) + 4 B (membership) per light and the
// seeds converted to double in chunks (~0.5 MB); the columns phase needs nothing per light.
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

#include "method_result.h"
#include "mrcs_clustering.h"
#include "ray_client.h"
#include "shading.h"

namespace manyl {

/// Wall-clock seconds of the three phases (rows include the Python tracing between calls).
struct MrcsTimes {
    double rows = 0.0, clustering = 0.0, columns = 0.0;
};

/// The MRCS method as a ShadowRayClient: rows, then clustering (inside the fill_rays call that
/// finds the rows done, GIL released), then the representatives' full columns.
class Mrcs final : public ShadowRayClient {
public:
    /// `rows`: indices of the sampled gather points. With `columns` ≥ the number of lights,
    /// every light is its own cluster of weight 1 (zero columns included): the exhaustive sum.
    /// Sparse lights are exact columns of their own, beyond `columns`: a light that at most
    /// kSparseRows sampled rows receive even unshadowed (a narrow beam, a spot between the
    /// rows) while the exact columns' light evaluations stay below kUnreachedEvaluations × the
    /// evaluations MRCS makes anyway (rows × lights + columns × gather points); then, fewest
    /// reached rows first, lights reaching at most kSparseShare of the rows while their
    /// estimated rays — a light reaching k of R rows lights about (k + 1)/R of the gather
    /// points — stay within kSparseRays × the rays MRCS casts anyway and their evaluations
    /// within kSparseEvaluations × its own (all exact columns within kUnreachedEvaluations ×). Measured (ground and box at spread 60°, 64/64, relative
    /// RMSE against exhaustive, 180° gives 0.80–0.87 %; tests/stress/test_scenes.py::test11b):
    /// ray budget 1× the columns' rays 1.4–2.5 %, 4× 0.45–0.61 %; rays as MRCS's (4.5× the
    /// columns' there) with evaluations 1× / 4× / 8× MRCS's: 1.4–2.3 / 0.85–0.98 / 0.17–0.42 %;
    /// an evaluation costs about what a ray does: at 8× the local-lights scene's columns took
    /// 20 s instead of 4.7 s at 1× (bench_mrcs --scene local). A few rows tell the clustering
    /// little about a light that lights a few pixels between them (two beams through the same
    /// two rows look alike and light different pixels), and its exact column costs a ray only
    /// where it reaches (evaluations where it does not are far cheaper than rays).
    static constexpr uint32_t kSparseRows = 1;
    static constexpr double kSparseShare = 0.5;
    static constexpr double kSparseRays = 1.0;
    static constexpr double kUnreachedEvaluations = 8.0;
    static constexpr double kSparseEvaluations = 4.0;
    Mrcs(const PointLights &lights, const GatherPoints &gather, const Materials &materials,
         const ShadingOptions &options, std::vector<uint32_t> rows, size_t columns, uint64_t seed);
    size_t fill_rays(float *origins, float *directions, float *tmax, size_t capacity) override;
    void submit(const uint8_t *visible, size_t count) override;

    const MethodResult &result() const { return result_; }
    const ReducedMatrix &reduced() const { return reduced_; }
    const Clustering &clustering() const { return clustering_; }
    const std::vector<Representative> &representatives() const { return reps_; }
    const MrcsTimes &times() const { return times_; }
    uint64_t row_rays() const { return row_rays_; }
    /// True once the rows are done: the next fill_rays batches are columns.
    bool rows_done() const { return phase_ != Phase::kRows; }
    /// Per light: the sampled rows that receive it even unshadowed (evaluate_light nonzero).
    const std::vector<uint32_t> &row_reach() const { return row_reach_; }

private:
    enum class Phase { kRows, kColumns, kDone };
    struct RowPending {
        uint32_t light, row;
        float lum;
    };
    struct ColumnPending {
        uint32_t gather;
        bool indirect;
        Vec3 value;     ///< already multiplied by the representative's weight
        float removed;  ///< weighted luminance the clamp removed
    };
    size_t fill_row_rays(float *origins, float *directions, float *tmax, size_t capacity);
    size_t fill_column_rays(float *origins, float *directions, float *tmax, size_t capacity);
    void finish_rows();

    const PointLights &lights_;
    const GatherPoints &gather_;
    const Materials &materials_;
    ShadingOptions options_;
    std::vector<uint32_t> rows_;
    size_t columns_;
    uint64_t seed_;
    Phase phase_ = Phase::kRows;
    size_t next_gather_ = 0, next_light_ = 0;  // cursor of the current phase
    std::vector<RowPending> row_pending_;
    std::vector<ColumnPending> column_pending_;
    ReducedMatrix reduced_;
    Clustering clustering_;
    std::vector<Representative> reps_;
    std::vector<uint32_t> row_reach_;  ///< per light: the sampled rows where evaluate_light was nonzero
    MethodResult result_;
    MrcsTimes times_;
    uint64_t row_rays_ = 0;
    bool started_ = false;
    std::chrono::steady_clock::time_point phase_start_;
};

}  // namespace manyl
