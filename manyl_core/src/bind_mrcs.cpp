// Bindings of matrix row-column sampling and its clustering (mrcs.h, mrcs_clustering.h).
// Reduced matrices cross as numpy arrays of shape (columns, rows): numpy row j is ρj.
#include "bindings.h"
#include "mrcs.h"
#include "mrcs_clustering.h"

#include <numeric>

namespace manyl {

using ReducedArray = nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

static ReducedMatrix reduced(ReducedArray a) { return ReducedMatrix::from_columns(a.data(), a.shape(0), a.shape(1)); }

static nb::ndarray<nb::numpy, int32_t> assignment(std::vector<int32_t> &&cluster_of) {
    const size_t n = cluster_of.size();
    return owned_array(std::move(cluster_of), {n});
}

void bind_mrcs(nb::module_ &m) {
    m.def("clustering_cost",
          [](ReducedArray r, Array1<int32_t> cluster_of) {
              const ReducedMatrix R = reduced(r);
              const auto a = to_vector(cluster_of);
              nb::gil_scoped_release release;
              return clustering_cost(R, a);
          },
          nb::arg("reduced"), nb::arg("cluster_of"), D(clustering_cost));
    m.def("seed_weights",
          [](ReducedArray r) {
              const ReducedMatrix R = reduced(r);
              std::vector<uint32_t> all(R.columns);
              std::iota(all.begin(), all.end(), 0u);
              std::vector<double> alpha;
              {
                  nb::gil_scoped_release release;
                  alpha = seed_weights(R, all);
              }
              return owned_array(std::move(alpha), {R.columns});
          },
          nb::arg("reduced"), D(seed_weights));
    m.def("cluster_by_sampling",
          [](ReducedArray r, size_t samples, uint64_t seed) {
              const ReducedMatrix R = reduced(r);
              std::vector<int32_t> a;
              {
                  nb::gil_scoped_release release;
                  a = cluster_by_sampling(R, samples, seed);
              }
              return assignment(std::move(a));
          },
          nb::arg("reduced"), nb::arg("samples"), nb::arg("seed"), D(cluster_by_sampling));
    m.def("split_clusters",
          [](ReducedArray r, Array1<int32_t> cluster_of, size_t target, uint64_t seed) {
              const ReducedMatrix R = reduced(r);
              const auto given = to_vector(cluster_of);
              std::vector<int32_t> a;
              {
                  nb::gil_scoped_release release;
                  a = split_clusters(R, given, target, seed);
              }
              return assignment(std::move(a));
          },
          nb::arg("reduced"), nb::arg("cluster_of"), nb::arg("target"), nb::arg("seed"), D(split_clusters));
    m.def("cluster_columns",
          [](ReducedArray r, size_t columns, uint64_t seed, double sampling_fraction) {
              const ReducedMatrix R = reduced(r);
              Clustering c;
              {
                  nb::gil_scoped_release release;
                  c = cluster_columns(R, columns, seed, sampling_fraction);
              }
              return assignment(std::move(c.cluster_of));
          },
          nb::arg("reduced"), nb::arg("columns"), nb::arg("seed"), nb::arg("sampling_fraction") = 2.0 / 3.0,
          D(cluster_columns));

    nb::class_<Mrcs> cls(m, "Mrcs", D(Mrcs));
    cls.def("__init__",
            [](Mrcs *self, const PointLights &l, const GatherPoints &g, const Materials &mt, const ShadingOptions &o,
               Array1<uint32_t> rows, size_t columns, uint64_t seed) {
                new (self) Mrcs(l, g, mt, o, to_vector(rows), columns, seed);
            },
            nb::arg("lights"), nb::arg("gather"), nb::arg("materials"), nb::arg("options"), nb::arg("rows"),
            nb::arg("columns"), nb::arg("seed"), nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>(),
            nb::keep_alive<1, 4>());
    bind_method(cls);
    cls.def_prop_ro("reduced_matrix",
                    [](const Mrcs &s) {
                        return owned_array(s.reduced().to_columns(), {s.reduced().columns, s.reduced().rows});
                    },
                    nb::rv_policy::automatic, D(Mrcs, reduced_matrix))
        .def_prop_ro("cluster_of", [](const Mrcs &s) { return assignment(std::vector(s.clustering().cluster_of)); },
                     nb::rv_policy::automatic, D(Mrcs, cluster_of))
        .def_prop_ro("clusters", [](const Mrcs &s) { return s.clustering().count; })
        .def_prop_ro("zero_columns", [](const Mrcs &s) { return s.clustering().zero_columns; })
        .def_prop_ro("zero_clusters", [](const Mrcs &s) { return s.clustering().zero_clusters; }, D(Mrcs, zero_clusters))
        .def_prop_ro("unreached_exact", [](const Mrcs &s) { return s.clustering().unreached_exact; },
                     D(Mrcs, unreached_exact))
        .def_prop_ro("matrix_bytes", [](const Mrcs &s) { return s.reduced().bytes(); })
        .def_prop_ro("row_rays", &Mrcs::row_rays)
        .def_prop_ro("rows_done", &Mrcs::rows_done, D(Mrcs, rows_done))
        .def_prop_ro("row_reach",
                     [](const Mrcs &s) { return owned_array(std::vector(s.row_reach()), {s.row_reach().size()}); },
                     nb::rv_policy::automatic, D(Mrcs, row_reach))
        .def_prop_ro("representatives",
                     [](const Mrcs &s) {
                         std::vector<uint32_t> light;
                         std::vector<float> weight;
                         for (const Representative &r : s.representatives()) {
                             light.push_back(r.light);
                             weight.push_back(r.weight);
                         }
                         const size_t n = light.size();
                         return nb::make_tuple(owned_array(std::move(light), {n}), owned_array(std::move(weight), {n}));
                     },
                     D(Mrcs, representatives))
        .def_prop_ro("times",
                     [](const Mrcs &s) {
                         nb::dict d;
                         d["rows"] = s.times().rows;
                         d["clustering"] = s.times().clustering;
                         d["columns"] = s.times().columns;
                         return d;
                     },
                     D(Mrcs, times));
}

}  // namespace manyl
