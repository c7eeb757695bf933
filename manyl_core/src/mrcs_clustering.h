// Clustering of the reduced columns for matrix row-column sampling (Hašan, Pellacini, Bala 2007,
// "Matrix Row-Column Sampling for the Many-Light Problem", sec. 4): the objective, clustering by
// sampling, divide-and-conquer splitting, the combined algorithm, and the representatives.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "rng.h"

namespace manyl {

/// The reduced matrix R (rows × lights), stored column by column: reduced_column(j) is ρj,
/// `rows` floats padded with zeros to `stride` (a multiple of 8, for the SIMD dot products).
struct ReducedMatrix {
    size_t rows = 0, columns = 0, stride = 0;
    std::vector<float> data;  // columns × stride

    ReducedMatrix() = default;
    ReducedMatrix(size_t rows_, size_t columns_);
    /// From `columns` × `rows` floats, ρj at values[j·rows]; std::invalid_argument naming
    /// `reduced[j, k]` if one is not finite.
    static ReducedMatrix from_columns(const float *values, size_t columns, size_t rows);
    /// ρj at out[j·rows] (`columns` × `rows`, without the padding).
    std::vector<float> to_columns() const;
    float *reduced_column(size_t j) { return data.data() + j * stride; }
    const float *reduced_column(size_t j) const { return data.data() + j * stride; }
    size_t bytes() const { return data.size() * sizeof(float); }
};

/// A partition of the columns: cluster_of[j] ∈ [0, count), or kZeroCluster for a zero column.
struct Clustering {
    static constexpr int32_t kZeroCluster = -1;
    std::vector<int32_t> cluster_of;
    size_t count = 0;
    size_t zero_columns = 0;
    size_t zero_clusters = 0;  ///< clusters kept for the zero columns (mrcs.cpp, keep_zero_columns)
    size_t unreached_exact = 0;  ///< sparse lights (few rows receive them unshadowed), each its own exact column (mrcs.h)
};

/// ‖ρj‖ of every column, in double.
std::vector<double> column_norms(const ReducedMatrix &R);

/// The columns of nonzero norm, in order.
std::vector<uint32_t> nonzero_columns(const std::vector<double> &norms);

/// The members of each cluster c ∈ [0, count) of an assignment (kZeroCluster: in none).
std::vector<std::vector<uint32_t>> cluster_members(const std::vector<int32_t> &cluster_of, size_t count);

/// The assignment of `columns` columns to `clusters` (kZeroCluster for a column in none).
std::vector<int32_t> assignment_of(const std::vector<std::vector<uint32_t>> &clusters, size_t columns);

/// std::invalid_argument unless `cluster_of` has `columns` entries, each ≥ kZeroCluster.
void check_assignment(const std::vector<int32_t> &cluster_of, size_t columns);

/// Σ_C Σ_{i,j∈C} ‖ρi‖‖ρj‖ − ρi·ρj = Σ_C (Σ_C‖ρ‖)² − ‖Σ_C ρ‖² (Hašan 2007, sec. 4); zero
/// columns add nothing. std::invalid_argument on a bad assignment (check_assignment).
double clustering_cost(const ReducedMatrix &R, const std::vector<int32_t> &cluster_of);

/// α_i = Σ_j cost({i, j}) = ‖ρi‖·Σ_j‖ρj‖ − ρi·Σ_j ρj over `members`: the seed weights of
/// clustering by sampling (Hašan 2007, sec. 4, "clustering by sampling").
std::vector<double> seed_weights(const ReducedMatrix &R, const std::vector<uint32_t> &members);

/// Clustering by sampling (Hašan 2007, sec. 4): draw `samples` seeds ∝ α with replacement,
/// scale each to the mass it stands for (ρ̃s = multiplicity·ρs / (samples·ps)), assign every
/// member to the seed of least d(i, s) = ‖ρi‖‖ρ̃s‖ − ρi·ρ̃s. Returns the clusters' members
/// (as many clusters as distinct seeds).
std::vector<std::vector<uint32_t>> cluster_by_sampling(const ReducedMatrix &R,
                                                       const std::vector<uint32_t> &members,
                                                       size_t samples, Rng &rng);

/// cluster_by_sampling of the nonzero columns with Rng(seed), as an assignment (zero columns:
/// kZeroCluster).
std::vector<int32_t> cluster_by_sampling(const ReducedMatrix &R, size_t samples, uint64_t seed);

/// Divide and conquer (Hašan 2007, sec. 4, "clustering by top-down splitting"): split the
/// cluster of highest cost along a random projection (the best two-interval split of the
/// projected, norm-weighted points) until there are `target` clusters or none can be split.
void split_clusters(const ReducedMatrix &R, std::vector<std::vector<uint32_t>> &clusters,
                    size_t target, Rng &rng);

/// split_clusters of the nonempty clusters of an assignment (checked: check_assignment) with
/// Rng(seed), as an assignment; the clusters are renumbered in order.
std::vector<int32_t> split_clusters(const ReducedMatrix &R, const std::vector<int32_t> &cluster_of,
                                    size_t target, uint64_t seed);

/// The combined algorithm (Hašan 2007, sec. 4): `sampling_fraction` of the clusters by
/// sampling, the rest by splitting the costliest. Zero columns get kZeroCluster. With
/// `columns` ≥ the number of nonzero columns every nonzero column is its own cluster.
Clustering cluster_columns(const ReducedMatrix &R, size_t columns, uint64_t seed,
                           double sampling_fraction = 2.0 / 3.0);

/// One representative per cluster, drawn ∝ ‖ρ‖, and its weight Σ_C‖ρ‖ / ‖ρ_rep‖.
struct Representative {
    uint32_t light;
    float weight;
};
std::vector<Representative> pick_representatives(const ReducedMatrix &R, const Clustering &c,
                                                  Rng &rng);

}  // namespace manyl
