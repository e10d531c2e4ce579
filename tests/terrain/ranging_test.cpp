// The 8-channel ultrasonic ranging: analytic ranges over flat ground at any attitude, the nearest return of the cone
// over a slope and a step, noise, dropouts and false echoes as configured and reproducible, no heap allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "helisim/terrain/ranging.hpp"

#include "allocation_counter.hpp"

namespace helisim::terrain {
namespace {

constexpr double kRes = 0.1;  // OctoMap voxel size [m]

RangingConfig noiseless(RangingConfig c) {
  for (auto& ch : c.channels) {
    ch.noise_sigma_m = ch.noise_sigma_per_m = ch.dropout_probability = ch.false_echo_probability = 0.0;
  }
  return c;
}

std::unique_ptr<Terrain> flat_embree(double extent_m) {
  BuiltinTerrain b;
  parse_builtin("builtin:flat:extent_m=" + std::to_string(extent_m), b);
  return make_embree_terrain(builtin_mesh(b));
}

TEST(Ranging, FlatGroundAtAnyAttitudeIsTheAnalyticDistance) {
  const RangingModel model = build_ranging_model(noiseless(default_ranging_config()));
  BuiltinTerrain b;
  ASSERT_EQ(parse_builtin("builtin:flat:extent_m=20", b), "");  // beams reach 5 + 10.6 m: on the map
  const TriangleMesh mesh = builtin_mesh(b);
  const auto embree = make_embree_terrain(mesh);
  const auto octo = make_octomap_terrain(mesh_to_octree(mesh, kRes));
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> angle(-0.6, 0.6), heading(-3.14159, 3.14159), height(1.0, 8.0), pos(-5, 5);
  int valid_channels = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d cg(pos(rng), pos(rng), -height(rng));
    const Eigen::Matrix3d c = ned_from_body_euler(angle(rng), angle(rng), heading(rng));
    for (const Terrain* t : {embree.get(), octo.get()}) {
      RangingState state = make_ranging_state(model);
      ASSERT_TRUE(ranging_step(model, *t, cg, c, 0.0, state));
      const RangingReading& r = state.reading;
      // Straight down from the CG: its height, whatever the attitude.
      ASSERT_TRUE(r.height.valid);
      const double tol = t == embree.get() ? 0.01 : kRes;  // the 1 cm (exact mesh) / the map resolution
      EXPECT_NEAR(r.height.height_m, -cg.z(), tol);
      for (int ch = 0; ch < kRangingChannels; ++ch) {
        // Independent: each cone ray meets z = 0 at -z0 / d_z; the echo is the nearest within max range.
        const ChannelConfig& cfg = model.config.channels[ch];
        const Eigen::Vector3d o = cg + c * cfg.position_body_m;
        double expected = INFINITY;
        for (int i = 0; i < cfg.rays; ++i) {
          const Eigen::Vector3d d = c * model.rays_body[ch][i];
          if (d.z() > 1e-9 && -o.z() / d.z() <= cfg.max_range_m) expected = std::min(expected, -o.z() / d.z());
        }
        const bool expect_valid = std::isfinite(expected) && expected >= cfg.min_range_m;
        // OctoMap's range limit acts on the voxel entry: skip the channels within a voxel of the limits.
        if (t == octo.get() && std::isfinite(expected) && std::abs(expected - cfg.max_range_m) < 2 * kRes) continue;
        ASSERT_EQ(r.channels[ch].valid, expect_valid) << t->backend() << " channel " << cfg.name << " trial " << trial;
        if (!expect_valid) continue;
        ++valid_channels;
        // The nearest ray's d_z >= cos(0.6 * sqrt 2 + 30 deg + 15 deg) > 0.1: the OctoMap voxel error res/2 along it
        // stays below res / (2 d_z); Embree 1 cm.
        const double d_z_min = -o.z() / expected;
        const double tol_ch = t == embree.get() ? 0.01 : 0.5 * kRes / std::max(d_z_min, 0.1) + 1e-6;
        EXPECT_NEAR(r.channels[ch].range_m, expected, tol_ch) << t->backend() << " channel " << cfg.name;
      }
    }
  }
  EXPECT_GT(valid_channels, 1000);  // the check has teeth: most channels see the ground
}

TEST(Ranging, TheConeReturnsTheNearestSurfaceOverASlope) {
  // Slope grade 0.2: the perpendicular (11.3 deg off vertical) lies inside the 15 deg cone of the down channel, so
  // the echo is the perpendicular distance, not the vertical one (2 % longer).
  RangingConfig cfg = noiseless(default_ranging_config());
  cfg.channels[0].position_body_m.setZero();
  cfg.channels[0].rays = 64;
  const RangingModel model = build_ranging_model(cfg);
  BuiltinTerrain b;
  ASSERT_EQ(parse_builtin("builtin:slope:grade=0.2,extent_m=20", b), "");
  const auto terrain = make_embree_terrain(builtin_mesh(b));
  const double vertical = 3.0, perpendicular = vertical / std::sqrt(1.0 + 0.2 * 0.2);
  const ChannelReading r =
      channel_true_range(model, 0, *terrain, {2.0, 1.0, -b.height_up_m(2.0, 1.0) - vertical}, Eigen::Matrix3d::Identity());
  ASSERT_TRUE(r.valid);
  // 64 rays over the cap's solid angle 2 pi (1 - cos 15 deg) = 0.214 sr: neighbours ~ sqrt(0.214 / 64) = 0.058 rad
  // apart, so the nearest ray is within 0.041 rad of the perpendicular: range excess <= d (1/cos 0.041 - 1) = 2.5 mm.
  EXPECT_GE(r.range_m, perpendicular - 1e-5);
  EXPECT_LE(r.range_m, perpendicular / std::cos(0.041));
  EXPECT_LT(r.range_m, vertical - 0.03);  // clearly not the vertical distance
}

TEST(Ranging, TheConeReturnsTheNearestSurfaceOverAStep) {
  // Lower tread z = 0 for north < 5, upper tread 0.5 m up for north >= 5, riser at north = 5 (steps, width 5).
  RangingConfig cfg = noiseless(default_ranging_config());
  cfg.channels[0].position_body_m.setZero();
  cfg.channels[0].rays = 64;
  const RangingModel model = build_ranging_model(cfg);
  BuiltinTerrain b;
  ASSERT_EQ(parse_builtin("builtin:steps:step_m=0.5,width_m=5,extent_m=10", b), "");
  const auto embree = make_embree_terrain(builtin_mesh(b));
  const auto octo = make_octomap_terrain(mesh_to_octree(builtin_mesh(b), kRes));
  const Eigen::Vector3d o(4.7, 0.0, -2.0);  // 2 m over the lower tread, 0.3 m short of the riser
  // Independent per-ray intersection with the three planes of the step.
  double expected = INFINITY;
  for (int i = 0; i < cfg.channels[0].rays; ++i) {
    const Eigen::Vector3d d = model.rays_body[0][i];
    const double t_upper = (-0.5 - o.z()) / d.z(), t_lower = -o.z() / d.z();
    if (o.x() + t_upper * d.x() >= 5.0) expected = std::min(expected, t_upper);
    else if (o.x() + t_lower * d.x() < 5.0) expected = std::min(expected, t_lower);
    if (d.x() > 0.0) {
      const double t_riser = (5.0 - o.x()) / d.x(), z = o.z() + t_riser * d.z();
      if (z >= -0.5 && z <= 0.0) expected = std::min(expected, t_riser);
    }
  }
  ASSERT_LT(expected, 2.0 - 0.2);  // the upper tread is inside the cone and nearer than the floor below
  const ChannelReading re = channel_true_range(model, 0, *embree, o, Eigen::Matrix3d::Identity());
  const ChannelReading ro = channel_true_range(model, 0, *octo, o, Eigen::Matrix3d::Identity());
  ASSERT_TRUE(re.valid && ro.valid);
  EXPECT_NEAR(re.range_m, expected, 1e-5);  // exact mesh in float32
  // Voxels: the upper tread's top is on the grid (0.5 m); the nearest ray enters it within res / d_z (cos 15 deg).
  EXPECT_NEAR(ro.range_m, expected, kRes / std::cos(0.2618));
}

TEST(Ranging, NoiseDropoutsAndFalseEchoesAsConfiguredAndReproducible) {
  RangingConfig cfg = default_ranging_config();
  for (auto& ch : cfg.channels) {
    ch.noise_sigma_m = 0.02;
    ch.noise_sigma_per_m = 0.01;
    ch.dropout_probability = 0.05;
    ch.false_echo_probability = 0.02;
  }
  cfg.seed = 1234;
  const RangingModel model = build_ranging_model(cfg);
  const auto terrain = flat_embree(30);
  const Eigen::Vector3d cg(0, 0, -4.55);  // the down channel (0.55 m below the CG) is 4 m up
  const Eigen::Matrix3d level = Eigen::Matrix3d::Identity();
  RangingState a = make_ranging_state(model), b = make_ranging_state(model);
  const int n = 20000;
  int dropouts = 0, false_echoes = 0, normal = 0;
  double sum = 0, sum2 = 0;
  for (int k = 0; k < n; ++k) {
    const double t = k * model.period_s;
    ranging_step(model, *terrain, cg, level, t, a);
    ranging_step(model, *terrain, cg, level, t, b);
    const ChannelReading& r = a.reading.channels[0];
    ASSERT_EQ(r.valid, b.reading.channels[0].valid);  // same seed, same readings
    if (r.valid) {
      ASSERT_EQ(r.range_m, b.reading.channels[0].range_m);
    }
    if (!r.valid) { ++dropouts; continue; }
    const double e = r.range_m - 4.0;
    if (std::abs(e) > 0.3) { ++false_echoes; continue; }  // 5 sigma: a false echo (uniform over 0.2..10 m)
    ++normal;
    sum += e;
    sum2 += e * e;
  }
  const double sigma = 0.02 + 0.01 * 4.0;
  const double mean = sum / normal, sd = std::sqrt(sum2 / normal - mean * mean);
  // Standard errors at n ~ 1.9e4: mean sigma/sqrt(n) = 4.4e-4 m, sd sigma/sqrt(2n) = 3.1e-4 m; 5 of them allowed.
  EXPECT_NEAR(mean, 0.0, 5 * sigma / std::sqrt(normal));
  EXPECT_NEAR(sd, sigma, 5 * sigma / std::sqrt(2.0 * normal));
  // Binomial counts: dropout p = 0.05 (sd sqrt(n p (1-p)) = 31); false echoes p = 0.95 * 0.02 * (1 - 0.6 / 9.8)
  // (those landing within 0.3 m of the truth are not seen as false) = 0.0189, sd 19; 5 sd allowed.
  EXPECT_NEAR(dropouts, 0.05 * n, 5 * std::sqrt(n * 0.05 * 0.95));
  const double p_false = 0.95 * 0.02 * (1.0 - 0.6 / 9.8);
  EXPECT_NEAR(false_echoes, p_false * n, 5 * std::sqrt(n * p_false));
  // Another seed gives other readings.
  cfg.seed = 99;
  const RangingModel other = build_ranging_model(cfg);
  RangingState c = make_ranging_state(other), d = make_ranging_state(model);
  int differ = 0;
  for (int k = 0; k < 50; ++k) {
    ranging_step(other, *terrain, cg, level, k * 0.05, c);
    ranging_step(model, *terrain, cg, level, k * 0.05, d);
    differ += c.reading.channels[0].range_m != d.reading.channels[0].range_m;
  }
  EXPECT_GT(differ, 40);
}

TEST(Ranging, NoiseGrowsWithRangeAsConfigured) {
  RangingConfig cfg = noiseless(default_ranging_config());
  cfg.channels[0].noise_sigma_m = 0.01;
  cfg.channels[0].noise_sigma_per_m = 0.02;
  cfg.seed = 77;
  const RangingModel model = build_ranging_model(cfg);
  const auto terrain = flat_embree(30);
  for (double range : {1.0, 8.0}) {
    RangingState s = make_ranging_state(model);
    const int n = 8000;
    double sum = 0, sum2 = 0;
    for (int k = 0; k < n; ++k) {
      ranging_step(model, *terrain, {0, 0, -range - 0.55}, Eigen::Matrix3d::Identity(), k * model.period_s, s);
      const double e = s.reading.channels[0].range_m - range;
      sum += e;
      sum2 += e * e;
    }
    const double sigma = 0.01 + 0.02 * range;  // 0.03 m at 1 m, 0.17 m at 8 m
    const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    // Standard error of a standard deviation sigma / sqrt(2n) (0.8 % of sigma); 5 of them allowed.
    EXPECT_NEAR(sd, sigma, 5 * sigma / std::sqrt(2.0 * n)) << "at " << range << " m";
  }
}

TEST(Ranging, UpdatesAtItsRateAndHoldsBetween) {
  RangingConfig cfg = default_ranging_config();
  cfg.update_rate_hz = 20.0;
  const RangingModel model = build_ranging_model(cfg);
  const auto terrain = flat_embree(30);
  RangingState s = make_ranging_state(model);
  int updates = 0;
  for (int k = 0; k < 1000; ++k) updates += ranging_step(model, *terrain, {0, 0, -3}, Eigen::Matrix3d::Identity(), k * 0.01, s);
  EXPECT_EQ(updates, 200);  // 10 s at 20 Hz from a 100 Hz frame
  EXPECT_EQ(s.reading.updates, 200);
}

TEST(Ranging, ConfigErrorsNameTheKey) {
  RangingConfig cfg = default_ranging_config();
  cfg.channels[3].rays = 0;
  EXPECT_NE(check_ranging_config(cfg).find("channels[3].rays"), std::string::npos);
  cfg = default_ranging_config();
  cfg.update_rate_hz = 100.0;
  EXPECT_NE(check_ranging_config(cfg).find("update_rate_hz"), std::string::npos);
  EXPECT_THROW(build_ranging_model(cfg), std::invalid_argument);
}

TEST(Ranging, OutsideTheMapIsInvalidNotACrash) {
  const RangingModel model = build_ranging_model(default_ranging_config());
  const auto terrain = flat_embree(10);
  RangingState s = make_ranging_state(model);
  ranging_step(model, *terrain, {500, 0, -3}, Eigen::Matrix3d::Identity(), 0.0, s);
  EXPECT_FALSE(s.reading.height.valid);
  for (const auto& ch : s.reading.channels) EXPECT_FALSE(ch.valid);
  ranging_step(model, *terrain, {NAN, 0, -3}, Eigen::Matrix3d::Identity(), 1.0, s);
  EXPECT_FALSE(s.reading.height.valid);
}

TEST(Ranging, TheFrameUpdateAllocatesNothing) {
  const RangingModel model = build_ranging_model(default_ranging_config());
  BuiltinTerrain b;
  parse_builtin("builtin:hills:extent_m=20", b);
  const auto embree = make_embree_terrain(builtin_mesh(b));
  const auto octo = make_octomap_terrain(mesh_to_octree(builtin_mesh(b), 0.2));
  for (const Terrain* t : {embree.get(), octo.get()}) {
    RangingState s = make_ranging_state(model);
    ranging_step(model, *t, {0, 0, -5}, Eigen::Matrix3d::Identity(), 0.0, s);  // warm-up
    const long before = test::allocations();
    for (int k = 1; k < 200; ++k)
      ranging_step(model, *t, {0.01 * k, 0, -5}, ned_from_body_euler(0.1, -0.05, 0.01 * k), k * 0.01, s);
    EXPECT_EQ(test::allocations() - before, 0) << t->backend();
    EXPECT_GT(s.reading.updates, 30);
  }
}

}  // namespace
}  // namespace helisim::terrain
