#pragma once
/// @file ranging.hpp
/// The R-50's 8-channel ultrasonic ranging system (thesis Ch. 1: "an 8 channel ultrasonic ranging system"; the thesis
/// does not give the placement, so the default layout below is helisim's, documented in docs/terrain.md) and the
/// height above terrain straight down from the CG.
///
/// Each channel is a cone of half-angle `beam_half_angle_rad` sampled by `rays` rays (the axis, then a sunflower
/// spiral of equal solid angle out to the rim: cos(theta_i) = 1 - (1 - cos a) i / (N - 1), phi_i = i * 137.5 deg);
/// the echo is the nearest return of the cone, as an ultrasonic transducer reports the first echo. A return closer
/// than min_range_m (transducer ring-down) or beyond max_range_m is invalid. Measurement model:
///   r_meas = r_true + n,  n ~ N(0, (sigma0 + k_sigma r_true)^2)     (range-growing noise)
///   with probability p_drop no echo (invalid), with probability p_false a false echo uniform in [min, max] range.
/// The RNG is a seeded helisim::random::NormalRng in the state (mt19937_64 with platform-independent uniforms and
/// normals): the same seed gives the same readings on every platform.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>

#include "helisim/terrain/terrain.hpp"
#include "helisim/random/normal.hpp"

namespace helisim::terrain {

inline constexpr int kRangingChannels = 8;
inline constexpr int kMaxRaysPerCone = 64;

struct ChannelConfig {
  std::string name;
  Eigen::Vector3d position_body_m = Eigen::Vector3d::Zero();  ///< transducer relative to the CG, body axes
  Eigen::Vector3d direction_body = Eigen::Vector3d::UnitZ();   ///< beam axis, body axes (normalized by build)
  double beam_half_angle_rad = 0.0;                            ///< cone half-angle
  int rays = 16;                                               ///< 1 .. kMaxRaysPerCone
  double min_range_m = 0.2, max_range_m = 10.0;
  double noise_sigma_m = 0.0;        ///< sigma0
  double noise_sigma_per_m = 0.0;    ///< k_sigma: sigma grows by this per metre of range
  double dropout_probability = 0.0;
  double false_echo_probability = 0.0;
};

struct RangingConfig {
  std::array<ChannelConfig, kRangingChannels> channels;
  double update_rate_hz = 20.0;             ///< 10 .. 40 Hz; readings are held between updates
  double height_max_range_m = 200.0;        ///< search depth of the height straight down from the CG
  std::uint64_t seed = 1;
};

/// The default layout (helisim's choice, see docs/terrain.md): transducers on the landing gear, 0.55 m below the CG.
///   0 down        straight down at the CG
///   1..4 fwd_down, aft_down, left_down, right_down   30 deg off vertical at the skid ends
///   5..7 forward, left, right                         horizontal, obstacle ranging
/// 16 rays per cone, 20 Hz, noise sigma = 0.01 m + 0.005 r, 1 % dropouts, 0.2 % false echoes, 0.2 .. 10 m
/// (typical of 40 kHz transducers such as the Polaroid 6500: 15 deg beam half-angle at -6 dB, 0.15 .. 10.7 m).
RangingConfig default_ranging_config();

/// Empty when usable, otherwise the key and reason ("channels[3].rays: must be 1..64").
std::string check_ranging_config(const RangingConfig& config);

/// Configuration with the cone rays precomputed in body axes (built once, never changes).
struct RangingModel {
  RangingConfig config;
  std::array<std::array<Eigen::Vector3d, kMaxRaysPerCone>, kRangingChannels> rays_body{};
  double period_s = 0.05;
};
/// Throws std::invalid_argument with check_ranging_config's message.
RangingModel build_ranging_model(const RangingConfig& config);

struct ChannelReading {
  bool valid = false;
  double range_m = std::numeric_limits<double>::quiet_NaN();  ///< measured (with noise), NaN when invalid
  double true_range_m = std::numeric_limits<double>::quiet_NaN();  ///< nearest return before noise, NaN on no return
};

struct RangingReading {
  HeightReading height;                          ///< from the CG straight down, every step, no noise
  std::array<ChannelReading, kRangingChannels> channels;
  double stamp_s = -1.0;                         ///< time of the last channel update
  long updates = 0;
};

/// Per-run state: the RNG and the last reading.
struct RangingState {
  helisim::random::NormalRng rng;
  double next_update_s = 0.0;
  RangingReading reading;
};
RangingState make_ranging_state(const RangingModel& model);

/// One frame: the height below the CG always, the channels when t_s has reached the next update time (returns
/// true then). `ned_from_body` rotates body vectors into NED. No heap allocation.
bool ranging_step(const RangingModel& model, const Terrain& terrain, const Eigen::Vector3d& cg_ned_m,
                  const Eigen::Matrix3d& ned_from_body, double t_s, RangingState& state);

/// Noise-free nearest return of one channel (the cone's minimum), for tests and the CLI.
ChannelReading channel_true_range(const RangingModel& model, int channel, const Terrain& terrain,
                                  const Eigen::Vector3d& cg_ned_m, const Eigen::Matrix3d& ned_from_body);

/// NED from body for 3-2-1 Euler angles (phi roll, theta pitch, psi yaw) [rad].
Eigen::Matrix3d ned_from_body_euler(double phi_rad, double theta_rad, double psi_rad);

}  // namespace helisim::terrain
