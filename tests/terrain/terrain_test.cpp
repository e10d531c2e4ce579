// The terrain query on both backends: analytic distances over flat, sloped and stepped ground, Embree against
// OctoMap on the same terrain, positions outside the map.
#include <gtest/gtest.h>

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "helisim/terrain/mesh.hpp"
#include "helisim/terrain/terrain.hpp"
#include "helisim/flight_model/constants.hpp"

namespace helisim::terrain {
namespace {

constexpr double kRes = 0.1;  // OctoMap voxel size used throughout [m]

BuiltinTerrain builtin(const std::string& spec) {
  BuiltinTerrain b;
  EXPECT_EQ(parse_builtin(spec, b), "");
  return b;
}

Eigen::Vector3d random_down_direction(std::mt19937& rng, double max_off_vertical_rad) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double t = max_off_vertical_rad * std::sqrt(u(rng)), p = kTwoPi * u(rng);
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

TEST(Terrain, FlatGroundIsTheAnalyticDistanceOnBothBackends) {
  // A flat ground 1.37 m high: NED z = -1.37; a ray from z0 with direction d meets it at (-1.37 - z0) / d_z.
  const BuiltinTerrain b = builtin("builtin:flat:height_m=1.37,extent_m=20");
  const TriangleMesh mesh = builtin_mesh(b);
  const auto embree = make_embree_terrain(mesh);
  const auto octo = make_octomap_terrain(mesh_to_octree(mesh, kRes));
  std::mt19937 rng(11);
  // Rays up to 1 rad off vertical from 5 m travel at most 7.8 m sideways: they stay on the 20 m map.
  std::uniform_real_distribution<double> pos(-6.0, 6.0), height(0.5, 5.0);
  double worst_embree = 0.0, worst_octo = 0.0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d o(pos(rng), pos(rng), -1.37 - height(rng));
    const Eigen::Vector3d d = random_down_direction(rng, 1.0);
    const double expected = (-1.37 - o.z()) / d.z();
    const RayHit he = embree->cast(o, d, 50.0), ho = octo->cast(o, d, 50.0);
    ASSERT_TRUE(he.hit && ho.hit);
    worst_embree = std::max(worst_embree, std::abs(he.distance_m - expected));
    worst_octo = std::max(worst_octo, std::abs(ho.distance_m - expected));
    EXPECT_NEAR(he.distance_m, expected, 0.01);  // the 1 cm for exact geometry (float32 gives ~1e-6 m)
    EXPECT_NEAR(he.normal_ned.z(), -1.0, 1e-6);  // up, facing the origin
    // The voxel tops sit within res/2 of the surface (1.37 is not on the 0.1 m grid), along the ray / d_z.
    EXPECT_NEAR(ho.distance_m, expected, 0.5 * kRes / d.z() + 1e-6);
  }
  std::cout << "flat: worst |error| embree " << worst_embree << " m, octomap " << worst_octo << " m\n";
  const HeightReading h = height_above_terrain(*embree, {1.0, 2.0, -4.0}, 100.0);
  ASSERT_TRUE(h.valid);
  EXPECT_NEAR(h.height_m, 4.0 - 1.37, 1e-5);  // float32 coordinates: ~1e-6 m
}

TEST(Terrain, SlopeAndStepsAreExact) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> pos(-6.0, 6.0);
  for (const char* spec : {"builtin:slope:grade=0.3,extent_m=10", "builtin:steps:step_m=0.5,width_m=2,extent_m=10"}) {
    const BuiltinTerrain b = builtin(spec);
    const TriangleMesh mesh = builtin_mesh(b);
    const auto embree = make_embree_terrain(mesh);
    const auto octo = make_octomap_terrain(mesh_to_octree(mesh, kRes));
    for (int i = 0; i < 300; ++i) {
      const double n = pos(rng), e = pos(rng);
      const double ground = b.height_up_m(n, e);
      const HeightReading he = height_above_terrain(*embree, {n, e, -ground - 3.0}, 100.0);
      const HeightReading ho = height_above_terrain(*octo, {n, e, -ground - 3.0}, 100.0);
      ASSERT_TRUE(he.valid && ho.valid) << spec;
      EXPECT_NEAR(he.height_m, 3.0, 1e-5) << spec;  // exact mesh, float32 coordinates
      // Voxel rounding res/2, plus the surface's change across half a voxel (slope 0.3 * res/2; a riser within
      // half a voxel of the column centre can lift it by a whole step, which the tolerance excludes below).
      const bool near_riser = b.name == "steps" && std::abs(n / b.width_m - std::round(n / b.width_m)) * b.width_m < kRes;
      if (!near_riser) {
        EXPECT_NEAR(ho.height_m, 3.0, 0.5 * kRes + 0.3 * 0.5 * kRes) << spec << " at " << n;
      }
    }
  }
}

TEST(Terrain, EmbreeAndOctomapAgreeWithinTheResolution) {
  // Hills of amplitude 1.5 m and wavelength 30 m: max slope 2 pi 1.5 / 30 = 0.31 (along both axes: 0.44 diagonal).
  const BuiltinTerrain b = builtin("builtin:hills:amplitude_m=1.5,wavelength_m=30,extent_m=15,spacing_m=0.25");
  const TriangleMesh mesh = builtin_mesh(b);
  const auto embree = make_embree_terrain(mesh);
  const auto octo = make_octomap_terrain(mesh_to_octree(mesh, kRes));
  const double slope_max = kTwoPi * 1.5 / 30.0 * std::sqrt(2.0);
  // Vertical offset of the voxel surface: rounding res/2 plus the change over half a voxel diagonal.
  const double vertical_error = 0.5 * kRes + slope_max * kRes / std::sqrt(2.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-10.0, 10.0);
  std::vector<double> diffs_vertical, diffs_oblique;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d o(pos(rng), pos(rng), -b.amplitude_m - 2.0 - 3.0 * std::abs(pos(rng)) / 10.0);
    const bool vertical = i % 2 == 0;
    const Eigen::Vector3d d = vertical ? Eigen::Vector3d::UnitZ() : random_down_direction(rng, 0.8);
    const RayHit he = embree->cast(o, d, 60.0), ho = octo->cast(o, d, 60.0);
    ASSERT_TRUE(he.hit && ho.hit);
    const double diff = std::abs(he.distance_m - ho.distance_m);
    (vertical ? diffs_vertical : diffs_oblique).push_back(diff);
    // Along the ray the vertical offset grows by 1 / |d . n| (n: Embree's normal, facing the ray).
    EXPECT_LE(diff, vertical_error / std::abs(d.dot(he.normal_ned)) + 1e-6) << i;
    if (vertical) {
      EXPECT_LE(diff, kRes);  // the "within the map resolution" straight down
    }
  }
  for (auto* v : {&diffs_vertical, &diffs_oblique}) {
    std::sort(v->begin(), v->end());
    std::cout << (v == &diffs_vertical ? "hills vertical" : "hills oblique (<= 46 deg)") << ": |embree - octomap| median "
              << (*v)[v->size() / 2] << " m, p95 " << (*v)[v->size() * 95 / 100] << " m, max " << v->back()
              << " m (res " << kRes << " m)\n";
  }
}

TEST(Terrain, OutsideTheMapIsAnInvalidReading) {
  const TriangleMesh mesh = builtin_mesh(builtin("builtin:flat:extent_m=5"));
  const auto embree = make_embree_terrain(mesh);
  const auto octo = make_octomap_terrain(mesh_to_octree(mesh, kRes));
  for (const Terrain* t : {embree.get(), octo.get()}) {
    EXPECT_FALSE(height_above_terrain(*t, {20.0, 0.0, -3.0}, 100.0).valid) << t->backend();
    EXPECT_FALSE(height_above_terrain(*t, {1e9, -1e9, -3.0}, 100.0).valid) << t->backend();
    EXPECT_FALSE(height_above_terrain(*t, {std::nan(""), 0.0, -3.0}, 100.0).valid) << t->backend();
    EXPECT_FALSE(t->cast({1e7, 0.0, -3.0}, Eigen::Vector3d::UnitZ(), 100.0).hit) << t->backend();
    EXPECT_FALSE(t->cast({0.0, 0.0, -3.0}, Eigen::Vector3d::UnitZ(), 2.0).hit) << t->backend();  // beyond max range
    EXPECT_FALSE(t->cast({0.0, 0.0, -3.0}, -Eigen::Vector3d::UnitZ(), 100.0).hit) << t->backend();  // looking up
    EXPECT_TRUE(height_above_terrain(*t, {0.0, 0.0, -3.0}, 100.0).valid) << t->backend();
  }
}

TEST(Terrain, BundlesEqualSingleRays) {
  const TriangleMesh mesh = builtin_mesh(builtin("builtin:hills:extent_m=20"));
  const auto embree = make_embree_terrain(mesh);
  std::mt19937 rng(9);
  std::vector<Eigen::Vector3d> dirs(37);  // two full packets and a partial one
  for (auto& d : dirs) d = random_down_direction(rng, 1.0);
  std::vector<RayHit> hits(dirs.size());
  const Eigen::Vector3d o(1.0, -2.0, -6.0);
  embree->cast_bundle(o, dirs.data(), static_cast<int>(dirs.size()), 40.0, hits.data());
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const RayHit single = embree->cast(o, dirs[i], 40.0);
    ASSERT_EQ(single.hit, hits[i].hit);
    if (single.hit) {
      EXPECT_NEAR(single.distance_m, hits[i].distance_m, 1e-5);  // same float32 kernel, ~1e-6 m
    }
  }
}

TEST(Terrain, BuiltinSpecsAreChecked) {
  BuiltinTerrain b;
  EXPECT_NE(parse_builtin("builtin:mountains", b).find("unknown builtin"), std::string::npos);
  EXPECT_NE(parse_builtin("builtin:hills:amplitude_m=x", b).find("amplitude_m"), std::string::npos);
  EXPECT_NE(parse_builtin("builtin:hills:height=2", b).find("unknown"), std::string::npos);
  EXPECT_NE(parse_builtin("builtin:flat:extent_m=-1", b).find("extent_m"), std::string::npos);
  EXPECT_EQ(parse_builtin("builtin:steps:step_m=0.25,width_m=3", b), "");
  EXPECT_DOUBLE_EQ(b.step_m, 0.25);
  EXPECT_NE(check_mesh(TriangleMesh{}), "");
  EXPECT_THROW(make_embree_terrain(TriangleMesh{}), std::invalid_argument);
}

}  // namespace
}  // namespace helisim::terrain
