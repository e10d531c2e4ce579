// Ray casting and ranging throughput (Google Benchmark; report medians with --benchmark_repetitions=5
// --benchmark_report_aggregates_only=true on this shared machine). Rays per second are the items_per_second counter.
//   Embree single rays (rtcIntersect1) against 16-ray packets (rtcIntersect16) from one origin, as a sonar cone;
//   OctoMap OcTree::castRay on the same terrain converted at 0.1 m; the full 8-channel ranging frame.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "helisim/terrain/ranging.hpp"

namespace {

namespace ht = helisim::terrain;

/// Hills 100 m x 100 m (the default builtin:hills), converted once for OctoMap.
struct Scene {
  ht::TriangleMesh mesh;
  std::unique_ptr<ht::Terrain> embree, octomap;
  std::vector<Eigen::Vector3d> origins, directions;
  Scene() {
    ht::BuiltinTerrain b;
    ht::parse_builtin("builtin:hills", b);
    mesh = ht::builtin_mesh(b);
    embree = ht::make_embree_terrain(mesh);
    octomap = ht::make_octomap_terrain(ht::mesh_to_octree(mesh, 0.1));
    // Downward cones from 1..8 m above the terrain: 16 directions within 15 deg of a random axis near vertical.
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> pos(-40, 40), h(1, 8), u(0, 1);
    for (int i = 0; i < 1024; ++i) {
      origins.emplace_back(pos(rng), pos(rng), -b.height_up_m(0, 0) - 2.0 - h(rng));
      const Eigen::Vector3d axis = Eigen::Vector3d(0.3 * (u(rng) - 0.5), 0.3 * (u(rng) - 0.5), 1.0).normalized();
      for (int k = 0; k < 16; ++k)
        directions.push_back((axis + 0.26 * Eigen::Vector3d(u(rng) - 0.5, u(rng) - 0.5, 0.0)).normalized());
    }
  }
};
const Scene& scene() {
  static const Scene s;
  return s;
}

void BM_EmbreeSingleRay(benchmark::State& state) {
  const Scene& s = scene();
  std::size_t i = 0;
  for (auto _ : state) {
    for (int k = 0; k < 16; ++k) benchmark::DoNotOptimize(s.embree->cast(s.origins[i], s.directions[16 * i + k], 20.0));
    i = (i + 1) % s.origins.size();
  }
  state.SetItemsProcessed(state.iterations() * 16);
}
BENCHMARK(BM_EmbreeSingleRay);

void BM_EmbreePacket16(benchmark::State& state) {
  const Scene& s = scene();
  ht::RayHit hits[16];
  std::size_t i = 0;
  for (auto _ : state) {
    s.embree->cast_bundle(s.origins[i], &s.directions[16 * i], 16, 20.0, hits);
    benchmark::DoNotOptimize(hits);
    i = (i + 1) % s.origins.size();
  }
  state.SetItemsProcessed(state.iterations() * 16);
}
BENCHMARK(BM_EmbreePacket16);

void BM_OctomapCastRay(benchmark::State& state) {
  const Scene& s = scene();
  std::size_t i = 0;
  for (auto _ : state) {
    for (int k = 0; k < 16; ++k) benchmark::DoNotOptimize(s.octomap->cast(s.origins[i], s.directions[16 * i + k], 20.0));
    i = (i + 1) % s.origins.size();
  }
  state.SetItemsProcessed(state.iterations() * 16);
}
BENCHMARK(BM_OctomapCastRay);

/// One ranging update: 8 channels x N rays plus the height below the CG (arg: rays per cone; backend 0 Embree,
/// 1 OctoMap). Items are rays.
void BM_RangingUpdate(benchmark::State& state) {
  const Scene& s = scene();
  ht::RangingConfig cfg = ht::default_ranging_config();
  for (auto& ch : cfg.channels) ch.rays = static_cast<int>(state.range(0));
  const ht::RangingModel model = ht::build_ranging_model(cfg);
  ht::RangingState st = ht::make_ranging_state(model);
  const ht::Terrain& t = state.range(1) == 0 ? *s.embree : *s.octomap;
  std::size_t i = 0;
  double time = 0.0;
  for (auto _ : state) {
    time += model.period_s;  // every call is an update
    ht::ranging_step(model, t, s.origins[i], ht::ned_from_body_euler(0.05, -0.03, 0.01 * i), time, st);
    benchmark::DoNotOptimize(st.reading);
    i = (i + 1) % s.origins.size();
  }
  state.SetItemsProcessed(state.iterations() * (8 * state.range(0) + 1));
  state.SetLabel(t.backend());
}
BENCHMARK(BM_RangingUpdate)->Args({16, 0})->Args({32, 0})->Args({16, 1});

void BM_MeshToOctree(benchmark::State& state) {
  ht::BuiltinTerrain b;
  ht::parse_builtin("builtin:hills:extent_m=20", b);
  const ht::TriangleMesh mesh = ht::builtin_mesh(b);
  for (auto _ : state) benchmark::DoNotOptimize(ht::mesh_to_octree(mesh, 0.1));
}
BENCHMARK(BM_MeshToOctree)->Unit(benchmark::kMillisecond);

}  // namespace
