#include "helisim/terrain/ranging.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/kinematics.hpp"

namespace helisim::terrain {

RangingConfig default_ranging_config() {
  RangingConfig c;
  const double s30 = 0.5, c30 = 0.8660254037844386;
  struct Layout {
    const char* name;
    Eigen::Vector3d position, direction;
  };
  // Transducers on the landing gear 0.55 m below the CG; skid ends 0.6 m fore/aft, skids 0.35 m left/right.
  const Layout layout[kRangingChannels] = {
      {"down", {0.0, 0.0, 0.55}, {0.0, 0.0, 1.0}},
      {"fwd_down", {0.6, 0.0, 0.55}, {s30, 0.0, c30}},
      {"aft_down", {-0.6, 0.0, 0.55}, {-s30, 0.0, c30}},
      {"left_down", {0.0, -0.35, 0.55}, {0.0, -s30, c30}},
      {"right_down", {0.0, 0.35, 0.55}, {0.0, s30, c30}},
      {"forward", {0.6, 0.0, 0.45}, {1.0, 0.0, 0.0}},
      {"left", {0.0, -0.35, 0.45}, {0.0, -1.0, 0.0}},
      {"right", {0.0, 0.35, 0.45}, {0.0, 1.0, 0.0}},
  };
  for (int i = 0; i < kRangingChannels; ++i) {
    ChannelConfig& ch = c.channels[i];
    ch.name = layout[i].name;
    ch.position_body_m = layout[i].position;
    ch.direction_body = layout[i].direction;
    ch.beam_half_angle_rad = 15.0 * kDegree;
    ch.rays = 16;
    ch.min_range_m = 0.2;
    ch.max_range_m = 10.0;
    ch.noise_sigma_m = 0.01;
    ch.noise_sigma_per_m = 0.005;
    ch.dropout_probability = 0.01;
    ch.false_echo_probability = 0.002;
  }
  return c;
}

std::string check_ranging_config(const RangingConfig& c) {
  if (!(c.update_rate_hz >= 10.0 && c.update_rate_hz <= 40.0)) return "update_rate_hz: must be in [10, 40] Hz";
  if (!(c.height_max_range_m > 0.0) || !std::isfinite(c.height_max_range_m))
    return "height_max_range_m: must be positive and finite";
  for (int i = 0; i < kRangingChannels; ++i) {
    const ChannelConfig& ch = c.channels[i];
    const std::string key = "channels[" + std::to_string(i) + "].";
    if (!ch.position_body_m.allFinite()) return key + "position_body_m: must be finite";
    if (!ch.direction_body.allFinite() || ch.direction_body.norm() < 1e-9) return key + "direction_body: must be non-zero";
    if (!(ch.beam_half_angle_rad >= 0.0 && ch.beam_half_angle_rad < 1.5)) return key + "beam_half_angle_rad: must be in [0, 1.5)";
    if (ch.rays < 1 || ch.rays > kMaxRaysPerCone) return key + "rays: must be 1.." + std::to_string(kMaxRaysPerCone);
    if (!(ch.min_range_m >= 0.0 && ch.max_range_m > ch.min_range_m && std::isfinite(ch.max_range_m)))
      return key + "min_range_m/max_range_m: need 0 <= min < max, finite";
    if (!(ch.noise_sigma_m >= 0.0) || !(ch.noise_sigma_per_m >= 0.0) || !std::isfinite(ch.noise_sigma_m + ch.noise_sigma_per_m))
      return key + "noise: sigmas must be non-negative and finite";
    for (double p : {ch.dropout_probability, ch.false_echo_probability})
      if (!(p >= 0.0 && p <= 1.0)) return key + "dropout/false echo probability: must be in [0, 1]";
  }
  return "";
}

RangingModel build_ranging_model(const RangingConfig& config) {
  if (const std::string e = check_ranging_config(config); !e.empty()) throw std::invalid_argument(e);
  RangingModel m;
  m.config = config;
  m.period_s = 1.0 / config.update_rate_hz;
  constexpr double kGolden = 2.399963229728653;  // pi (3 - sqrt 5): the sunflower angle
  for (int c = 0; c < kRangingChannels; ++c) {
    ChannelConfig& ch = m.config.channels[c];
    ch.direction_body.normalize();
    // An orthonormal frame (axis, e1, e2) around the beam axis.
    const Eigen::Vector3d axis = ch.direction_body;
    const Eigen::Vector3d helper = std::abs(axis.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
    const Eigen::Vector3d e1 = axis.cross(helper).normalized(), e2 = axis.cross(e1);
    const double one_minus_cos = 1.0 - std::cos(ch.beam_half_angle_rad);
    for (int i = 0; i < ch.rays; ++i) {
      // Equal solid angle per ray from the axis (i = 0) to the rim (i = N - 1).
      const double cos_t = ch.rays == 1 ? 1.0 : 1.0 - one_minus_cos * i / (ch.rays - 1);
      const double sin_t = std::sqrt(std::max(0.0, 1.0 - cos_t * cos_t));
      const double phi = kGolden * i;
      m.rays_body[c][i] = (cos_t * axis + sin_t * (std::cos(phi) * e1 + std::sin(phi) * e2)).normalized();
    }
  }
  return m;
}

RangingState make_ranging_state(const RangingModel& model) {
  RangingState s;
  s.rng.seed(model.config.seed);
  return s;
}

Eigen::Matrix3d ned_from_body_euler(double phi, double theta, double psi) {
  return helisim::ned_from_body(Eigen::Vector3d(phi, theta, psi));
}

ChannelReading channel_true_range(const RangingModel& model, int c, const Terrain& terrain, const Eigen::Vector3d& cg,
                                  const Eigen::Matrix3d& ned_from_body) {
  const ChannelConfig& ch = model.config.channels[c];
  ChannelReading out;
  const Eigen::Vector3d origin = cg + ned_from_body * ch.position_body_m;
  if (!origin.allFinite() || !ned_from_body.allFinite() || !terrain.bounds().contains_horizontal(origin)) return out;
  std::array<Eigen::Vector3d, kMaxRaysPerCone> dirs;
  std::array<RayHit, kMaxRaysPerCone> hits;
  for (int i = 0; i < ch.rays; ++i) dirs[i] = ned_from_body * model.rays_body[c][i];
  terrain.cast_bundle(origin, dirs.data(), ch.rays, ch.max_range_m, hits.data());
  // The first echo: the nearest return over the cone.
  double nearest = std::numeric_limits<double>::infinity();
  for (int i = 0; i < ch.rays; ++i)
    if (hits[i].hit) nearest = std::min(nearest, hits[i].distance_m);
  if (!std::isfinite(nearest)) return out;
  out.true_range_m = nearest;
  out.valid = nearest >= ch.min_range_m && nearest <= ch.max_range_m;
  out.range_m = out.valid ? nearest : std::numeric_limits<double>::quiet_NaN();
  return out;
}

bool ranging_step(const RangingModel& model, const Terrain& terrain, const Eigen::Vector3d& cg_ned_m,
                  const Eigen::Matrix3d& ned_from_body, double t_s, RangingState& state) {
  RangingReading& r = state.reading;
  r.height = height_above_terrain(terrain, cg_ned_m, model.config.height_max_range_m);
  if (t_s + 1e-9 < state.next_update_s) return false;
  // Fixed-rate schedule; a late frame does not shift the following updates, a gap of several periods skips them.
  state.next_update_s = std::max(state.next_update_s + model.period_s, t_s + 0.5 * model.period_s);
  for (int c = 0; c < kRangingChannels; ++c) {
    const ChannelConfig& ch = model.config.channels[c];
    ChannelReading reading = channel_true_range(model, c, terrain, cg_ned_m, ned_from_body);
    // Draw the same count of numbers every update, so one channel's outcome does not shift another's stream.
    const double u_drop = state.rng.uniform(), u_false = state.rng.uniform(), u_false_range = state.rng.uniform();
    const double n = state.rng.normal();
    if (u_drop < ch.dropout_probability) {
      reading.valid = false;
      reading.range_m = std::numeric_limits<double>::quiet_NaN();
    } else if (u_false < ch.false_echo_probability) {
      reading.valid = true;
      reading.range_m = ch.min_range_m + u_false_range * (ch.max_range_m - ch.min_range_m);
    } else if (reading.valid) {
      const double sigma = ch.noise_sigma_m + ch.noise_sigma_per_m * reading.true_range_m;
      reading.range_m = std::clamp(reading.true_range_m + sigma * n, ch.min_range_m, ch.max_range_m);
    }
    r.channels[c] = reading;
  }
  r.stamp_s = t_s;
  ++r.updates;
  return true;
}

}  // namespace helisim::terrain
