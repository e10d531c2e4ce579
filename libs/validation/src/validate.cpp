#include "helisim/validation/validate.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <thread>

#include <Eigen/Dense>

#include "helisim/flight_model/constants.hpp"
#include "helisim/flight_model/ground_effect.hpp"
#include "helisim/plant/plant.hpp"

namespace helisim::validation {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Channels compared in the time domain, with the model state each one measures.
constexpr int kCompared[] = {ch::u, ch::v, ch::w, ch::p, ch::q, ch::r, ch::phi, ch::theta, ch::psi};
constexpr int kComparedState[] = {sx::u, sx::v, sx::w, sx::p, sx::q, sx::r, sx::phi, sx::theta, sx::psi};
// Noise floors per compared channel: below these a sensor is not believed (m/s, rad/s, rad).
constexpr double kNoiseFloor[] = {0.01, 0.01, 0.01, 0.002, 0.002, 0.002, 0.001, 0.001, 0.001};
/// The replay's trim height when the record has no h_agl: trim's and simulate's default (hub 7 R above the ground).
constexpr double kDefaultAltitudeM = 10.0;

/// Runs f(0) ... f(n - 1) on `threads` threads (the caller's among them), each index once.
template <class F>
void parallel_for(int threads, std::size_t n, F&& f) {
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (std::size_t i = next++; i < n; i = next++) f(i);
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads && static_cast<std::size_t>(w) < n; ++w) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
}

double interpolate(const std::vector<double>& t, const std::vector<double>& y, double tq) {
  if (tq <= t.front()) return y.front();
  if (tq >= t.back()) return y.back();
  const auto it = std::upper_bound(t.begin(), t.end(), tq);
  const std::size_t k = static_cast<std::size_t>(it - t.begin());
  const double a = (tq - t[k - 1]) / (t[k] - t[k - 1]);
  return (1.0 - a) * y[k - 1] + a * y[k];
}

double wrap_angle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

/// The record on the analysis grid, with everything each replay needs precomputed.
struct Prepared {
  double dt = 0.02;
  int n = 0;             // grid points
  int steady = 0;        // grid points of the steady start
  int segment = 0;       // grid points per segment
  std::vector<double> t;
  std::array<std::vector<double>, kControlCount> du;   // input deviation from the start
  std::array<std::vector<double>, kControlCount> du_mid;  // ... half a grid step later (the plant steps at dt/2)
  ControlVector u0 = ControlVector::Zero();            // recorded controls at the start (mean)
  // Each input's largest RMS deviation from its start over a segment (segment_s) after the steady start: a doublet
  // moves its channel however long the record around it is.
  std::array<double, kControlCount> input_rms{};
  std::vector<int> compared;                           // index into kCompared of each present channel
  std::array<std::vector<double>, 9> dy;               // measured deviation from the start, per kCompared
  std::array<std::vector<double>, 9> dy_smooth;        // smoothed (smooth_for_reinit), for the re-initialisation
  std::array<double, 9> y0{};                          // start means
  std::array<double, 9> sigma{};                       // noise level per channel
  // The same third-difference estimate on every second sample over sigma (1 for white noise), and whether the record's
  // sampling resolves the channel's noise (noise_ratio at most kMaxNoiseRatio).
  std::array<double, 9> noise_ratio{};
  std::array<bool, 9> noise_resolved{};
  std::array<std::vector<double>, 3> rate_slope;       // d/dt of the measured rates (smoothed), for the filter inverse
  // The measured rates' deviations (p, q, r) less a detected gyro pickup: what re-initialises the segments and feeds
  // the kinematic fit (dy keeps the pickup: the compared rates are the record's).
  std::array<std::vector<double>, 3> gyro_dev;
  std::array<double, 3> gyro_y0{};  // their start mean: the record's rates, less the pickup's start mean
  GyroPickup pickup;
  Eigen::Vector3d ground_velocity_ned = Eigen::Vector3d::Zero();
  /// Mean derivative of u, v, w, p, q, r over the steady start, (y(steady_s) - y(0)) / steady_s (0 for an absent
  /// channel): zero when the start is the steady flight validate assumes. Unsmoothed: the integral of y' is exact,
  /// and white noise sigma only adds sigma sqrt(2) / steady_s.
  std::array<double, 6> start_drift{};
  std::vector<double> height_agl_m;                    // measured CG height above ground (empty without h_agl)
  double height0_agl_m = std::numeric_limits<double>::infinity();  // its start mean
  double psi0 = 0.0;
  int residual_count = 0;
  double record_dt_s = 0.0;  // the record's mean sample interval (its timing resolution)
  std::array<double, kControlCount> input_interpolation_share{};  // ValidationResult::input_interpolation_share
};

/// White noise sigma of a sampled channel from its third differences, E[(d^3 y)^2] = 20 sigma^2, on every
/// `stride`-th sample: the signal's share of d^3 y grows as (omega dt)^6, so it is negligible only where the record
/// samples the motion finely.
double noise_sigma(const std::vector<double>& y, std::size_t stride = 1) {
  if (y.size() < 8 * stride) return 0.0;
  double s = 0.0;
  std::size_t m = 0;
  for (std::size_t k = 3 * stride; k < y.size(); k += stride, ++m) {
    const double d3 = y[k] - 3 * y[k - stride] + 3 * y[k - 2 * stride] - y[k - 3 * stride];
    s += d3 * d3;
  }
  return std::sqrt(s / m / 20.0);
}

/// Above this ratio of the noise estimate on every second sample to the one on every sample, a channel's noise is not
/// resolved: for white noise the two agree (their ratio's relative scatter is about 0.13 at 200 samples, the fewest of
/// a 20 s record at 10 Hz, so 1.5 is 3.8 sigma), while the signal leaks into the half-rate third differences 64 times
/// more than into the full-rate ones. On the independent generator's nominal record 6100 the ratio is 0.98-1.06 per
/// channel at 100 Hz and 1.38 at most at 50 Hz; r's is 2.7 at 20 Hz and 2.8 at 10 Hz, where the estimate is 1.9 and
/// 5.1 times the true 0.004 rad/s (docs/validation.md, eighth part).
constexpr double kMaxNoiseRatio = 1.5;

/// A delay or a gyro lag shorter than this fraction of the record's sample interval shifts no sample: the record's
/// timing resolution (half a sample, the largest timing error of the nearest sample).
constexpr double kResolvedSampleFraction = 0.5;

/// Local quadratic regression (Savitzky-Golay) of y: the value (dy_smooth[j]) and, for a rate, the slope (rate_slope)
/// at each grid point, for the re-initialisation. +-0.3 s for velocities and attitudes (noise about a quarter of a
/// sample's), +-0.08 s for the body rates, which the pilot and the fast yaw mode move too quickly for a longer window.
void smooth_for_reinit(Prepared& p, int j, const std::vector<double>& y) {
  p.dy_smooth[j].assign(p.n, 0.0);
  std::vector<double> slope(p.n, 0.0);
  const double half_s = (j >= 3 && j <= 5) ? 0.08 : 0.3;
  const int half = std::max(2, static_cast<int>(std::round(half_s / p.dt)));
  for (int k = 0; k < p.n; ++k) {
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (int q = std::max(0, k - half); q <= std::min(p.n - 1, k + half); ++q) {
      const double x = (q - k) * p.dt;
      const Eigen::Vector3d phi(1.0, x, x * x);
      a += phi * phi.transpose();
      b += phi * y[q];
    }
    const Eigen::Vector3d fit = a.ldlt().solve(b);
    p.dy_smooth[j][k] = fit[0];
    slope[k] = fit[1];
  }
  if (j >= 3 && j <= 5) p.rate_slope[j - 3] = slope;
}

/// Euler-angle rates of body rates (3-2-1): phi' = p + tan(th)(q sin(phi) + r cos(phi)), th' = q cos(phi) - r sin(phi),
/// psi' = (q sin(phi) + r cos(phi)) / cos(th).
Eigen::Matrix3d euler_rate_matrix(double phi, double th) {
  Eigen::Matrix3d e;
  const double sf = std::sin(phi), cf = std::cos(phi), tt = std::tan(th), ct = std::cos(th);
  e << 1, sf * tt, cf * tt, 0, cf, -sf, 0, sf / ct, cf / ct;
  return e;
}

/// GyroPickup's thresholds: the statistic on the strongest axis, and in each half of the record.
constexpr double kPickupDetect = 25.0;
constexpr double kPickupHalf = 12.5;
/// A detected line is held by each axis whose own statistic is at least this (exceeded by chance with probability
/// e^-9 = 1.2e-4 at a known frequency).
constexpr double kPickupAxis = 9.0;
/// ... and the line's amplitude in the attitude itself over its amplitude in e: a pickup is not in the attitude, while
/// the vehicle's own motion at f (a sine dwell) is, with a kinematic error (the trapezoid's on a coarse record) a small
/// fraction of it.
constexpr double kPickupMotionRatio = 1.0;
/// The lowest frequency searched: three periods in a 2 s segment, above the pilot's doublets (0.3-1 Hz).
constexpr double kPickupMinHz = 1.5;
/// The most lines searched for.
constexpr int kPickupMaxLines = 3;

/// Per segment of the grid an orthonormal basis of 1, x, x^2 (Gram-Schmidt; fewer functions in a segment of fewer
/// points): the slow part of the e series (the gyros' bias, scale and lag errors and the integration's start).
struct SegmentBasis {
  struct Segment {
    int from = 0, size = 0, functions = 0;
    std::vector<double> b[3];
  };
  std::vector<Segment> segments;
};
SegmentBasis segment_basis(const Prepared& p) {
  SegmentBasis sb;
  for (int s0 = 0; s0 < p.n; s0 += p.segment) {
    SegmentBasis::Segment sg;
    sg.from = s0;
    sg.size = std::min(p.n, s0 + p.segment) - s0;
    sg.functions = std::min(3, sg.size);
    const double mid = 0.5 * (sg.size - 1);
    for (int d = 0; d < sg.functions; ++d) {
      std::vector<double>& v = sg.b[d];
      v.resize(sg.size);
      for (int k = 0; k < sg.size; ++k) v[k] = std::pow((k - mid) * p.dt, d);
      for (int e = 0; e < d; ++e) {
        double dot = 0;
        for (int k = 0; k < sg.size; ++k) dot += v[k] * sg.b[e][k];
        for (int k = 0; k < sg.size; ++k) v[k] -= dot * sg.b[e][k];
      }
      double norm = 0;
      for (double x : v) norm += x * x;
      norm = std::sqrt(norm);
      for (double& x : v) x /= norm;
    }
    sb.segments.push_back(std::move(sg));
  }
  return sb;
}

/// Takes each segment's quadratic out of y.
void detrend_segments(const SegmentBasis& sb, std::vector<double>& y) {
  for (const auto& sg : sb.segments)
    for (int d = 0; d < sg.functions; ++d) {
      double dot = 0;
      for (int k = 0; k < sg.size; ++k) dot += sg.b[d][k] * y[sg.from + k];
      for (int k = 0; k < sg.size; ++k) y[sg.from + k] -= dot * sg.b[d][k];
    }
}

/// The line fit at one frequency over the whole segments [from, to): per axis the variance reduction and the cos/sin
/// coefficients of the least-squares fit of c cos + s sin with each segment's quadratic. e must have the quadratics
/// taken out already: then e . P c = e . c (P, the projection off them, is symmetric and idempotent), and only the
/// regressors' Gram matrix needs P: c . P c = |c|^2 - sum of the squared basis projections. cos and sin run by a
/// rotation per grid step.
struct LineFit {
  double reduction[3] = {0, 0, 0}, cos_rad[3] = {0, 0, 0}, sin_rad[3] = {0, 0, 0};
};
LineFit fit_line(const Prepared& p, const SegmentBasis& sb, const std::array<std::vector<double>, 3>& e, int axes,
                 double f_hz, int from, int to) {
  const double w = 2 * M_PI * f_hz;
  const double rc = std::cos(w * p.dt), rs = std::sin(w * p.dt);
  double ec[3] = {0, 0, 0}, es[3] = {0, 0, 0};
  double cc = 0, ss = 0, cs = 0;
  for (const auto& sg : sb.segments) {
    if (sg.from < from || sg.from >= to) continue;
    double c = std::cos(w * p.t[sg.from]), s = std::sin(w * p.t[sg.from]);
    double pc[3] = {0, 0, 0}, ps[3] = {0, 0, 0};
    for (int k = 0; k < sg.size; ++k) {
      const int q = sg.from + k;
      for (int a = 0; a < axes; ++a) {
        ec[a] += e[a][q] * c;
        es[a] += e[a][q] * s;
      }
      cc += c * c;
      ss += s * s;
      cs += c * s;
      for (int d = 0; d < sg.functions; ++d) {
        pc[d] += sg.b[d][k] * c;
        ps[d] += sg.b[d][k] * s;
      }
      const double c_next = c * rc - s * rs;
      s = s * rc + c * rs;
      c = c_next;
    }
    for (int d = 0; d < sg.functions; ++d) {
      cc -= pc[d] * pc[d];
      ss -= ps[d] * ps[d];
      cs -= pc[d] * ps[d];
    }
  }
  const double det = cc * ss - cs * cs;
  LineFit lf;
  if (det <= 1e-12 * std::max(1.0, cc * ss)) return lf;
  for (int a = 0; a < axes; ++a) {
    lf.cos_rad[a] = (ss * ec[a] - cs * es[a]) / det;
    lf.sin_rad[a] = (cc * es[a] - cs * ec[a]) / det;
    lf.reduction[a] = lf.cos_rad[a] * ec[a] + lf.sin_rad[a] * es[a];
  }
  return lf;
}

/// GyroPickup's search (see its documentation) on the grid's e series.
GyroPickup detect_gyro_pickup(const Prepared& p) {
  GyroPickup g;
  for (int j : {3, 4, 6, 7})
    if (p.dy[j].empty()) return g;
  const bool have_yaw = !p.dy[5].empty() && !p.dy[8].empty();
  const int axes = have_yaw ? 3 : 2;
  // e = attitude - running trapezoid of E(phi, theta) omega_m, per Euler axis.
  std::array<std::vector<double>, 3> e;
  for (int a = 0; a < axes; ++a) e[a].assign(p.n, 0.0);
  Eigen::Vector3d integral = Eigen::Vector3d::Zero(), prev = Eigen::Vector3d::Zero();
  for (int k = 0; k < p.n; ++k) {
    const Eigen::Vector3d om(p.y0[3] + p.dy[3][k], p.y0[4] + p.dy[4][k], have_yaw ? p.y0[5] + p.dy[5][k] : 0.0);
    const Eigen::Vector3d rate = euler_rate_matrix(p.y0[6] + p.dy[6][k], p.y0[7] + p.dy[7][k]) * om;
    if (k > 0) integral += 0.5 * (rate + prev) * p.dt;
    prev = rate;
    for (int a = 0; a < axes; ++a) {
      const double att = p.dy[6 + a][k] - p.dy[6 + a][0];
      e[a][k] = (a == 2 ? wrap_angle(att - integral[a]) : att - integral[a]);
    }
  }
  const SegmentBasis sb = segment_basis(p);
  std::array<std::vector<double>, 3> attitude;
  for (int a = 0; a < axes; ++a) {
    attitude[a] = p.dy[6 + a];
    detrend_segments(sb, attitude[a]);
    detrend_segments(sb, e[a]);
  }
  const double duration_s = p.n * p.dt;
  const double f_max = 0.4 / std::max(p.dt, p.record_dt_s);
  if (f_max <= kPickupMinHz || duration_s < 4.0) return g;
  const int dof_lost = 3 * ((p.n + p.segment - 1) / p.segment) + 2;
  const int mid = ((p.n / 2) / p.segment) * p.segment;
  for (int search = 0; search < kPickupMaxLines; ++search) {
    double energy[3] = {0, 0, 0};
    for (int a = 0; a < axes; ++a) {
      for (double v : e[a]) energy[a] += v * v;
      if (energy[a] <= 0) return g;
    }
    // Frequencies 4 times finer than the record's resolution (away from the lines found), then a golden-section
    // refinement around the best.
    auto objective = [&](double f) {
      const LineFit lf = fit_line(p, sb, e, axes, f, 0, p.n);
      double sum = 0;
      for (int a = 0; a < axes; ++a) sum += lf.reduction[a] / energy[a];
      return sum;
    };
    const double df = 0.25 / duration_s;
    double best_f = 0, best = -1;
    for (double f = kPickupMinHz; f <= f_max; f += df) {
      bool near_found = false;
      for (const PickupLine& l : g.lines) near_found = near_found || std::abs(f - l.frequency_hz) < 1.0 / duration_s;
      if (near_found) continue;
      const double v = objective(f);
      if (v > best) best = v, best_f = f;
    }
    if (best < 0) break;
    double lo = std::max(kPickupMinHz, best_f - df), hi = std::min(f_max, best_f + df);
    const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = hi - golden * (hi - lo), x2 = lo + golden * (hi - lo), v1 = objective(x1), v2 = objective(x2);
    for (int it = 0; it < 30; ++it) {
      if (v1 > v2) hi = x2, x2 = x1, v2 = v1, x1 = hi - golden * (hi - lo), v1 = objective(x1);
      else lo = x1, x1 = x2, v1 = v2, x2 = lo + golden * (hi - lo), v2 = objective(x2);
    }
    const double f = std::max(v1, v2) > best ? (v1 > v2 ? x1 : x2) : best_f;
    // The statistic per axis, in the whole record and in each half (whole segments).
    auto statistic = [&](const LineFit& lf, int a, int from, int to) {
      double en = 0;
      for (int k = from; k < to; ++k) en += e[a][k] * e[a][k];
      const int dof = (to - from) - dof_lost * (to - from) / p.n;
      const double var = (en - lf.reduction[a]) / std::max(1, dof);
      // A record coarser than the grid is interpolated onto it: its noise is correlated over record_dt / dt grid
      // points, and the record holds only dt / record_dt independent samples per point.
      return var > 0 ? lf.reduction[a] / (2 * var) * std::min(1.0, p.dt / p.record_dt_s) : 0.0;
    };
    const LineFit whole = fit_line(p, sb, e, axes, f, 0, p.n);
    const LineFit first = fit_line(p, sb, e, axes, f, 0, mid), second = fit_line(p, sb, e, axes, f, mid, p.n);
    const LineFit in_attitude = fit_line(p, sb, attitude, axes, f, 0, p.n);
    PickupLine line;
    line.frequency_hz = f;
    bool detected = false;
    for (int a = 0; a < axes; ++a) {
      line.statistic[a] = statistic(whole, a, 0, p.n);
      const double e_amp = std::hypot(whole.cos_rad[a], whole.sin_rad[a]);
      line.motion_ratio[a] = e_amp > 0 ? std::hypot(in_attitude.cos_rad[a], in_attitude.sin_rad[a]) / e_amp : kNaN;
      if (line.statistic[a] >= kPickupDetect && statistic(first, a, 0, mid) >= kPickupHalf &&
          statistic(second, a, mid, p.n) >= kPickupHalf && line.motion_ratio[a] < kPickupMotionRatio)
        detected = true;
    }
    for (int a = 0; a < axes && detected; ++a) {
      if (line.statistic[a] < kPickupAxis) continue;
      line.cos_rad[a] = whole.cos_rad[a];
      line.sin_rad[a] = whole.sin_rad[a];
      line.amplitude_rad_s[a] = 2 * M_PI * f * std::hypot(whole.cos_rad[a], whole.sin_rad[a]);
    }
    if (search == 0) g.strongest = line;
    if (!detected) break;
    g.detected = true;
    g.lines.push_back(line);
    // Take the line out of e (its detrended regressors) before the next search.
    std::vector<double> c(p.n), sn(p.n);
    for (int k = 0; k < p.n; ++k) {
      c[k] = std::cos(2 * M_PI * f * p.t[k]);
      sn[k] = std::sin(2 * M_PI * f * p.t[k]);
    }
    detrend_segments(sb, c);
    detrend_segments(sb, sn);
    for (int a = 0; a < axes; ++a)
      for (int k = 0; k < p.n; ++k) e[a][k] -= line.cos_rad[a] * c[k] + line.sin_rad[a] * sn[k];
  }
  return g;
}

/// Takes the pickup out of the rates that re-initialise the segments (gyro_dev, their smoothing and slopes): the
/// Euler-rate line E omega_pickup = -d/dt (c cos + s sin), mapped to body axes by E(phi, theta)^-1 at each point.
void remove_gyro_pickup(Prepared& p) {
  std::array<std::vector<double>, 3> line;
  for (int a = 0; a < 3; ++a) line[a].assign(p.n, 0.0);
  for (int k = 0; k < p.n; ++k) {
    Eigen::Vector3d euler_line = Eigen::Vector3d::Zero();
    for (const PickupLine& l : p.pickup.lines) {
      const double w = 2 * M_PI * l.frequency_hz, ck = std::cos(w * p.t[k]), sk = std::sin(w * p.t[k]);
      for (int a = 0; a < 3; ++a) euler_line[a] += w * (l.cos_rad[a] * sk - l.sin_rad[a] * ck);
    }
    const Eigen::Vector3d body = euler_rate_matrix(p.y0[6] + p.dy[6][k], p.y0[7] + p.dy[7][k]).inverse() * euler_line;
    for (int a = 0; a < 3; ++a) line[a][k] = body[a];
  }
  for (int a = 0; a < 3; ++a) {
    if (p.gyro_dev[a].empty()) continue;
    // Deviations from the start mean: the line's own start mean stays in y0.
    double start = 0;
    for (int k = 0; k < p.steady; ++k) start += line[a][k];
    start /= p.steady;
    for (int k = 0; k < p.n; ++k) p.gyro_dev[a][k] -= line[a][k] - start;
    p.gyro_y0[a] = p.y0[3 + a] - start;
    smooth_for_reinit(p, 3 + a, p.gyro_dev[a]);
  }
}

}  // namespace

std::array<double, kControlCount> input_interpolation_share(const FlightRecord& r, double t_from) {
  std::array<double, kControlCount> share{};
  const std::vector<double>& t = r.time_s;
  for (int i = 0; i < kControlCount; ++i) {
    const std::vector<double>& u = r.input_rad[i];
    // The start mean: the samples up to t_from (validate's steady start).
    double u0 = 0;
    int count = 0;
    for (std::size_t k = 0; k < t.size() && t[k] <= t_from; ++k, ++count) u0 += u[k];
    u0 = count ? u0 / count : (u.empty() ? 0.0 : u.front());
    double missed = 0, moved = 0;
    for (std::size_t k = 1; k + 1 < t.size(); ++k) {
      if (t[k] <= t_from) continue;
      const double w = (t[k] - t[k - 1]) / (t[k + 1] - t[k - 1]);
      const double m = u[k] - (u[k - 1] + w * (u[k + 1] - u[k - 1]));
      missed += m * m;
      moved += (u[k] - u0) * (u[k] - u0);
    }
    share[i] = moved > 0 ? missed / (1.5 * moved) : 0.0;
  }
  return share;
}

namespace {

Prepared prepare_record(const FlightRecord& r, const ValidationOptions& o, const GyroPickup* known_pickup = nullptr) {
  Prepared p;
  p.dt = o.grid_dt_s;
  const double t0 = r.time_s.front();
  p.n = static_cast<int>(std::floor((r.time_s.back() - t0) / p.dt)) + 1;
  p.steady = std::max(1, static_cast<int>(std::round(o.steady_s / p.dt)));
  p.segment = std::max(5, static_cast<int>(std::round(o.segment_s / p.dt)));
  p.t.resize(p.n);
  for (int k = 0; k < p.n; ++k) p.t[k] = t0 + k * p.dt;
  const double t_steady = t0 + o.steady_s;
  auto start_mean = [&](const std::vector<double>& y) {
    double s = 0;
    int c = 0;
    for (std::size_t k = 0; k < y.size() && r.time_s[k] <= t_steady; ++k, ++c) s += y[k];
    return c ? s / c : y.front();
  };
  for (int i = 0; i < kControlCount; ++i) {
    p.u0[i] = start_mean(r.input_rad[i]);
    p.du[i].resize(p.n);
    p.du_mid[i].resize(p.n);
    for (int k = 0; k < p.n; ++k) {
      p.du[i][k] = interpolate(r.time_s, r.input_rad[i], p.t[k]) - p.u0[i];
      p.du_mid[i][k] = interpolate(r.time_s, r.input_rad[i], p.t[k] + 0.5 * p.dt) - p.u0[i];
    }
  }
  for (int i = 0; i < kControlCount; ++i) {
    p.input_rms[i] = 0.0;
    for (int from = p.steady; from < p.n; from += p.segment) {
      const int to = std::min(p.n, from + p.segment);
      double sq = 0;
      for (int k = from; k < to; ++k) sq += p.du[i][k] * p.du[i][k];
      p.input_rms[i] = std::max(p.input_rms[i], std::sqrt(sq / (to - from)));
    }
  }
  for (int j = 0; j < 9; ++j) {
    const int c = kCompared[j];
    if (!r.present[c]) continue;
    // Heading re-initialises the model but is not compared: it integrates the yaw-rate error of each segment's start,
    // and r carries the same information.
    if (c != ch::psi) p.compared.push_back(j);
    p.y0[j] = start_mean(r.output[c]);
    p.sigma[j] = std::max(noise_sigma(r.output[c]), kNoiseFloor[j]);
    p.noise_ratio[j] = std::max(noise_sigma(r.output[c], 2), kNoiseFloor[j]) / p.sigma[j];
    p.noise_resolved[j] = p.noise_ratio[j] <= kMaxNoiseRatio;
    p.dy[j].resize(p.n);
    for (int k = 0; k < p.n; ++k) {
      double v = interpolate(r.time_s, r.output[c], p.t[k]) - p.y0[j];
      if (c == ch::psi) v = wrap_angle(v);
      p.dy[j][k] = v;
    }
    if (j >= 3 && j <= 5) {
      p.gyro_dev[j - 3] = p.dy[j];
      p.gyro_y0[j - 3] = p.y0[j];
    }
    smooth_for_reinit(p, j, p.dy[j]);
  }
  p.record_dt_s = r.time_s.size() > 1 ? (r.time_s.back() - t0) / static_cast<double>(r.time_s.size() - 1) : p.dt;
  p.input_interpolation_share = input_interpolation_share(r, t_steady);
  if (known_pickup) {
    p.pickup = *known_pickup;
  } else {
    p.pickup = detect_gyro_pickup(p);
  }
  if (p.pickup.detected) remove_gyro_pickup(p);
  for (int a = 0; a < 3; ++a)
    if (p.rate_slope[a].empty()) p.rate_slope[a].assign(p.n, 0.0);
  if (p.steady < p.n)
    for (int j = 0; j < 6; ++j)
      if (!p.dy_smooth[j].empty()) {
        const std::vector<double>& y = (j >= 3) ? p.gyro_dev[j - 3] : p.dy[j];
        p.start_drift[j] = (y[p.steady] - y[0]) / (p.steady * p.dt);
      }
  if (r.present[ch::h_agl]) {
    p.height0_agl_m = start_mean(r.output[ch::h_agl]);
    p.height_agl_m.resize(p.n);
    for (int k = 0; k < p.n; ++k) p.height_agl_m[k] = interpolate(r.time_s, r.output[ch::h_agl], p.t[k] + 0.25 * p.dt);
  }
  // Ground velocity at the start, for the trim target.
  const double phi0 = p.y0[6], th0 = p.y0[7];
  p.psi0 = r.present[ch::psi] ? p.y0[8] : 0.0;
  Eigen::Vector3d vb(r.present[ch::u] ? p.y0[0] : 0.0, r.present[ch::v] ? p.y0[1] : 0.0,
                     r.present[ch::w] ? p.y0[2] : 0.0);
  const double cf = std::cos(phi0), sf = std::sin(phi0), ct = std::cos(th0), st = std::sin(th0),
               cp = std::cos(p.psi0), sp = std::sin(p.psi0);
  Eigen::Matrix3d c_nb;  // body to NED, 3-2-1
  c_nb << ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp, ct * sp, sf * st * sp + cf * cp,
      cf * st * sp - sf * cp, -st, sf * ct, cf * ct;
  p.ground_velocity_ned = c_nb * vb;
  p.residual_count = static_cast<int>(p.compared.size()) * p.n + 6;
  return p;
}


/// The base's gyro model, the point the kinematic fit starts from and compares with.
struct GyroModel {
  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Zero();
  double time_constant_s = 0.0;
  Eigen::Vector3d scale = Eigen::Vector3d::Zero();  // s: omega_m = (1 + s) omega + b
};

/// The kinematic fit of the gyros' bias, scale factor and lag (Compatibility); cost_before at the base's gyro model.
/// An output-error fit over consecutive 1 s windows: in each, the measured attitude's change from the window's first
/// sample is predicted by the running trapezoid of E(phi, theta) (1 + k) (omega_m + tau omega_m' - b),
/// 1 + k = 1 / (1 + s), and both are centred on their window means, which takes the unknown attitude error of the
/// window's first sample out exactly (a nuisance intercept per window and axis). Every sample counts, not only a
/// window's end points. The residual is linear in (b, tau) for fixed k and in k for fixed (b, tau): Gauss-Newton from
/// the base's values. The integrated gyro noise correlates the samples of a window, so the covariance is the
/// delete-one-window jackknife (windows as independent clusters; linearised: each window's removal is one
/// Gauss-Newton step from the fit).
Compatibility check_compatibility(const Prepared& p, const GyroModel& nominal) {
  Compatibility c;
  const bool have_psi = !p.dy[8].empty();
  const int nw = std::max(4, static_cast<int>(std::round(1.0 / p.dt)));
  const int axes = have_psi ? 3 : 2;
  struct Sample {
    Eigen::Matrix3d e, e_omega, e_slope;
    Eigen::Vector3d measured;
  };
  std::vector<std::vector<Sample>> windows;
  auto abs_att = [&](int j, int k) { return p.y0[j] + p.dy[j][k]; };
  auto integrand = [&](int q, Eigen::Matrix3d& e, Eigen::Matrix3d& eo, Eigen::Matrix3d& es) {
    e = euler_rate_matrix(abs_att(6, q), abs_att(7, q));
    const Eigen::Vector3d om(p.gyro_y0[0] + p.gyro_dev[0][q], p.gyro_y0[1] + p.gyro_dev[1][q],
                             p.gyro_y0[2] + p.gyro_dev[2][q]);
    const Eigen::Vector3d sl(p.rate_slope[0][q], p.rate_slope[1][q], p.rate_slope[2][q]);
    eo = e * om.asDiagonal();
    es = e * sl.asDiagonal();
  };
  for (int k = 0; k + nw < p.n; k += nw) {
    std::vector<Sample> w(nw + 1);
    Eigen::Matrix3d e0, eo0, es0;
    integrand(k, e0, eo0, es0);
    w[0] = {Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(), Eigen::Vector3d::Zero()};
    for (int q = 1; q <= nw; ++q) {
      Eigen::Matrix3d e1, eo1, es1;
      integrand(k + q, e1, eo1, es1);
      const double h = 0.5 * p.dt;
      w[q].e = w[q - 1].e + h * (e0 + e1);
      w[q].e_omega = w[q - 1].e_omega + h * (eo0 + eo1);
      w[q].e_slope = w[q - 1].e_slope + h * (es0 + es1);
      w[q].measured << p.dy[6][k + q] - p.dy[6][k], p.dy[7][k + q] - p.dy[7][k],
          have_psi ? wrap_angle(p.dy[8][k + q] - p.dy[8][k]) : 0.0;
      e0 = e1, eo0 = eo1, es0 = es1;
    }
    windows.push_back(std::move(w));
  }
  c.windows = static_cast<int>(windows.size());
  if (c.windows * axes < 12 || c.windows < 6) return c;
  const int per = nw + 1;
  const int block = axes * per;  // rows of one window
  const int m = c.windows * block;
  using Vec7 = Eigen::Matrix<double, 7, 1>;
  Vec7 theta0;
  theta0 << nominal.bias_rad_s, nominal.time_constant_s, (1.0 / (1.0 + nominal.scale.array()) - 1.0).matrix();
  std::vector<int> free = {0, 1, 2, 3, 4, 5};
  if (have_psi) free.push_back(6);
  const int nf = static_cast<int>(free.size());
  auto residuals = [&](const Vec7& th, Eigen::VectorXd& r, Eigen::MatrixXd* jac) {
    r.resize(m);
    if (jac) jac->resize(m, nf);
    const Eigen::Vector3d b = th.head<3>(), one_k = Eigen::Vector3d::Ones() + th.tail<3>();
    const double tau = th[3];
    Eigen::Matrix<double, Eigen::Dynamic, 7> d(per, 7);
    Eigen::VectorXd rc(per);
    for (int w = 0; w < c.windows; ++w)
      for (int i = 0; i < axes; ++i) {
        for (int q = 0; q < per; ++q) {
          const Sample& sm = windows[w][q];
          double pred = 0.0;
          d(q, 3) = 0.0;
          for (int j = 0; j < 3; ++j) {
            const double inner = sm.e_omega(i, j) + tau * sm.e_slope(i, j) - b[j] * sm.e(i, j);
            pred += one_k[j] * inner;
            d(q, j) = -one_k[j] * sm.e(i, j);
            d(q, 3) += one_k[j] * sm.e_slope(i, j);
            d(q, 4 + j) = inner;
          }
          rc[q] = sm.measured[i] - pred;
        }
        const int row = w * block + i * per;
        r.segment(row, per) = rc.array() - rc.mean();
        if (jac)
          for (int f = 0; f < nf; ++f) jac->col(f).segment(row, per) = d.col(free[f]).array() - d.col(free[f]).mean();
      }
  };
  Vec7 theta = theta0;
  Eigen::VectorXd r;
  Eigen::MatrixXd jac;
  for (int iteration = 0; iteration < 8; ++iteration) {
    residuals(theta, r, &jac);
    const Eigen::VectorXd step = (jac.transpose() * jac).ldlt().solve(jac.transpose() * r);
    for (int f = 0; f < nf; ++f) theta[free[f]] += step[f];
    if (step.cwiseAbs().maxCoeff() < 1e-10) break;
  }
  residuals(theta, r, &jac);
  const Eigen::MatrixXd h = jac.transpose() * jac;
  // Delete-one-window jackknife: without window g the fit moves by (H - H_g)^-1 (-s_g), s_g = J_g^T r_g.
  const int g_count = c.windows;
  std::vector<Eigen::VectorXd> moved(g_count);
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(nf);
  for (int g = 0; g < g_count; ++g) {
    const auto jg = jac.middleRows(g * block, block);
    const Eigen::MatrixXd hg = jg.transpose() * jg;
    moved[g] = -(h - hg).ldlt().solve(jg.transpose() * r.segment(g * block, block));
    mean += moved[g] / g_count;
  }
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(nf, nf);
  for (int g = 0; g < g_count; ++g) cov += (moved[g] - mean) * (moved[g] - mean).transpose();
  cov *= static_cast<double>(g_count - 1) / g_count;
  // With about twenty windows the jackknife can come out small when a few windows carry an axis's information (record
  // 31660709, nothing hidden: roll scale -0.045 +- 0.007 by the jackknife): the larger of it and the residual-based
  // sigma^2 (J^T J)^-1 is taken.
  const Eigen::MatrixXd cov_residual = r.squaredNorm() / std::max(1, m - nf) * h.inverse();
  Vec7 sigma = Vec7::Zero();
  for (int f = 0; f < nf; ++f) sigma[free[f]] = std::sqrt(std::max(cov(f, f), cov_residual(f, f)));
  for (int i = 0; i < 3; ++i) {
    c.bias_rad_s[i] = theta[i], c.bias_sigma_rad_s[i] = sigma[i];
    const double one_k = 1.0 + theta[4 + i];
    c.scale[i] = 1.0 / one_k - 1.0;
    c.scale_sigma[i] = sigma[4 + i] / (one_k * one_k);  // ds/dk = -1 / (1 + k)^2
  }
  c.scale_identifiable[2] = have_psi;
  c.filter_time_constant_s = theta[3];
  c.filter_sigma_s = sigma[3];
  c.cost_after = r.squaredNorm() / m;
  residuals(theta0, r, nullptr);
  c.cost_before = r.squaredNorm() / m;
  c.valid = true;
  return c;
}

/// Time constant of the gyros' first-order low-pass, 0 without one.
double gyro_time_constant_s(double cutoff_hz) {
  return std::isfinite(cutoff_hz) && cutoff_hz > 0.0 ? 1.0 / (kTwoPi * cutoff_hz) : 0.0;
}

struct ReplayOutput {
  bool trimmed = false;
  plant::PlantTrim trim;
  std::array<std::vector<double>, 9> y;  // model deviations (filled when traces wanted)
};

/// The plant at the record's start: trimmed at its ground velocity and heading, at its start height above the flat
/// ground (the height the ground effect sees there).
plant::PlantTrim trim_at_start(const Prepared& p, const plant::PlantModel& m) {
  TrimTarget target;
  target.heading_rad = p.psi0;
  const double cp = std::cos(p.psi0), sp = std::sin(p.psi0);
  target.forward_m_s = p.ground_velocity_ned[0] * cp + p.ground_velocity_ned[1] * sp;
  target.sideward_m_s = -p.ground_velocity_ned[0] * sp + p.ground_velocity_ned[1] * cp;
  target.climb_m_s = -p.ground_velocity_ned[2];
  target.altitude_m = std::isfinite(p.height0_agl_m) ? p.height0_agl_m : kDefaultAltitudeM;
  return plant::trim(m, target);
}

/// The gyros' scale-factor and misalignment matrix (I + S)(I - [eps x]) of the deterministic response, column by
/// column (the response is linear in the rates).
Eigen::Matrix3d gyro_distortion(const sensors::TriadConfig& gyro) {
  sensors::TriadConfig c = gyro;
  c.lowpass_cutoff_hz = 0.0;
  c.bias.setZero();
  Eigen::Matrix3d d;
  sensors::ResponseState s;
  for (int i = 0; i < 3; ++i) d.col(i) = sensors::response(c, s, Eigen::Vector3d::Unit(i), 1.0);
  return d;
}

/// The offsets the start's drift asks for. A replay drives the model with trim + (u - u0) and re-initialises it at
/// trim + (y - y0), u0 and y0 the means over the steady start: exact only when that start is an equilibrium. A
/// closed-loop hover never is one: its controls move with the sensors' noise, and the 2 s mean of a 4-5 mrad jitter is
/// off the trim by its standard error (0.2 mrad of pedal in validate_hdf5_test's record, so that r drifted 0.015 rad/s
/// within each segment). For the linearized plant the mean of x' over the window is exactly
/// c = A (y0 - x*) + B (u0 - u*), so the measured drift c is the constant forcing the replay misses. It is put back as
/// a command offset d_u and a pitch and roll reference offset d_att (gravity's lever on u', v'), the six columns of
/// J = [B L, A_theta, A_phi] (L the linkage; with first-order flapping its fast tip-path-plane states at equilibrium,
/// J_s - A_sf A_ff^-1 J_f): J d = c over u', v', w', p', q', r' (absent channels left out), solved as a MAP estimate
/// against the noise of c and the start means' standard error. Zero on a steady start (c = 0).
struct StartOffset {
  Eigen::Vector4d controls = Eigen::Vector4d::Zero();  // d_u: the record's trim is u0 - d_u [rad]
  double theta = 0.0, phi = 0.0;                       // d_att: the model flies about trim + d_att [rad]
};

StartOffset start_offset(const Prepared& p, const plant::PlantModel& m, const plant::PlantTrim& pt,
                         const ValidationOptions& o) {
  StartOffset none;
  if (std::all_of(p.start_drift.begin(), p.start_drift.end(), [](double c) { return c == 0.0; })) return none;
  const double vi = pt.trim.outputs.inflow_mr_m_s;
  const StateVector& x0 = pt.trim.state;
  auto xdot_at = [&](const StateVector& x, const ControlVector& u) {
    StateVector d;
    plant::steady_derivatives(m, x, u, vi, d);
    return d;
  };
  auto state_column = [&](int i) {
    constexpr double h = 1e-5;
    StateVector up = x0, dn = x0;
    up[i] += h, dn[i] -= h;
    return StateVector((xdot_at(up, pt.rotor_controls) - xdot_at(dn, pt.rotor_controls)) / (2 * h));
  };
  const actuators::LinkageMatrix l = actuators::linkage_matrix(m.config.sections.actuators);
  Eigen::Matrix<double, kStateCount, 6> jac;  // per rad of command, per rad of attitude
  for (int i = 0; i < kControlCount; ++i) {
    constexpr double h = 1e-4;
    ControlVector up = pt.rotor_controls, dn = pt.rotor_controls;
    for (int r = 0; r < kControlCount; ++r) up[r] += h * l[r][i], dn[r] -= h * l[r][i];
    jac.col(i) = (xdot_at(x0, up) - xdot_at(x0, dn)) / (2 * h);
  }
  jac.col(4) = state_column(sx::theta);
  jac.col(5) = state_column(sx::phi);
  if (p.dy[7].empty()) jac.col(4).setZero();
  if (p.dy[6].empty()) jac.col(5).setZero();
  Eigen::Matrix<double, 6, 6> js = jac.topRows<6>();
  constexpr int fast[] = {sx::a1s, sx::b1s};
  Eigen::Matrix<double, kStateCount, 2> af;
  for (int f = 0; f < 2; ++f) af.col(f) = state_column(fast[f]);
  Eigen::Matrix2d aff;
  Eigen::Matrix<double, 2, 6> jf;
  for (int f = 0; f < 2; ++f) {
    aff(f, 0) = af(fast[f], 0);
    aff(f, 1) = af(fast[f], 1);
    jf.row(f) = jac.row(fast[f]);
  }
  if (std::abs(aff.determinant()) > 1e-9) js -= af.topRows<6>() * aff.inverse() * jf;
  // MAP estimate: c_j's noise is the endpoints' white noise, 2 sigma_j^2 / steady_s^2; the prior of each offset is
  // the standard error of a start mean as the trim residuals take it, trim_sigma_rad / sqrt(steady samples). So a
  // noisy record's drift, not significant, moves nothing; a noise-free one's is matched.
  const double t_s = p.steady * p.dt;
  Eigen::Matrix<double, 6, 6> normal =
      Eigen::Matrix<double, 6, 6>::Identity() * (p.steady / (o.trim_sigma_rad * o.trim_sigma_rad));
  Eigen::Matrix<double, 6, 1> rhs = Eigen::Matrix<double, 6, 1>::Zero();
  for (int j = 0; j < 6; ++j) {
    if (p.dy[j].empty()) continue;
    const double w = t_s * t_s / (2.0 * p.sigma[j] * p.sigma[j]);
    normal += w * js.row(j).transpose() * js.row(j);
    rhs += w * js.row(j).transpose() * p.start_drift[j];
  }
  const Eigen::Matrix<double, 6, 1> d = normal.ldlt().solve(rhs);
  if (!d.allFinite()) return none;
  StartOffset out;
  out.controls = d.head<4>();
  out.theta = d[4];
  out.phi = d[5];
  return out;
}

/// Replays the record through the plant of apply_extension(base, ext); writes prep.residual_count weighted
/// residuals. Returns whether the plant trimmed.
bool replay(const Prepared& p, const VehicleConfig& base, const ExtensionValues& ext, const ValidationOptions& o,
            double* residuals, ReplayOutput* out) {
  // Two plant steps per grid step: the recorded commands of a 100 Hz record are all used, and RK4 stays accurate
  // on the fast yaw and control-rotor modes.
  const plant::PlantModel m = plant::build_plant(apply_extension(base, ext), 0.5 * p.dt);
  const plant::PlantTrim pt = trim_at_start(p, m);
  const TrimResult& tr = pt.trim;
  const int nres = p.residual_count;
  if (!tr.converged) {
    for (int i = 0; i < nres; ++i) residuals[i] = 30.0;
    if (out) out->trimmed = false;
    return false;
  }
  if (out) {
    out->trimmed = true;
    out->trim = pt;
    for (int j : p.compared) out->y[j].assign(p.n, 0.0);
  }
  const StartOffset d_start = start_offset(p, m, pt, o);
  auto att_offset = [&](int j) { return j == 7 ? d_start.theta : j == 6 ? d_start.phi : 0.0; };
  const sensors::TriadConfig& gyro = m.config.sections.sensors.gyro;
  const double tau = gyro_time_constant_s(gyro.lowpass_cutoff_hz);
  const Eigen::Matrix3d undistort = gyro_distortion(gyro).inverse();
  plant::PlantState s;
  plant::reset(m, s, tr.state, tr.controls, 0, p.t.front());
  const Eigen::Vector3d gyro_trim = s.gyro_rad_s;
  auto huber = [&](double r) {
    const double a = std::abs(r), d = o.huber_delta;
    if (a <= d) return r;
    return std::copysign(std::sqrt(2 * d * a - d * d), r);
  };
  const int nc = static_cast<int>(p.compared.size());
  for (int k = 0; k < p.n; ++k) {
    if (k % p.segment == 0) {
      // Re-initialise the measured states: the model's trim plus the measured deviation; the rates through the
      // gyros' response inverted (its low-pass and distortion), the response's state at the measurement.
      Eigen::Vector3d gyro_dev = Eigen::Vector3d::Zero(), rate_dev = Eigen::Vector3d::Zero();
      for (int j : p.compared) {
        const double dev = p.dy_smooth[j][k];
        if (j >= 3 && j <= 5) {
          gyro_dev[j - 3] = dev;
          rate_dev[j - 3] = dev + tau * p.rate_slope[j - 3][k];
        } else {
          s.x[kComparedState[j]] = tr.state[kComparedState[j]] + dev + att_offset(j);
        }
      }
      s.x.segment<3>(sx::p) = tr.state.segment<3>(sx::p) + undistort * rate_dev;
      s.gyro.lowpass = gyro_trim + gyro_dev;
      s.gyro_rad_s = s.gyro.lowpass;
      if (!p.dy_smooth[8].empty()) s.x[sx::psi] = tr.state[sx::psi] + p.dy_smooth[8][k];
    }
    for (int c = 0; c < nc; ++c) {
      const int j = p.compared[c];
      double model_dev;
      if (j >= 3 && j <= 5) model_dev = s.gyro_rad_s[j - 3] - gyro_trim[j - 3];
      else model_dev = s.x[kComparedState[j]] - tr.state[kComparedState[j]] - att_offset(j);
      if (j == 8) model_dev = wrap_angle(model_dev);
      double r = (model_dev - p.dy[j][k]) / p.sigma[j];
      if (!std::isfinite(r)) r = 1e3;
      residuals[c * p.n + k] = huber(std::clamp(r, -1e3, 1e3));
      if (out) out->y[j][k] = model_dev;
    }
    const double height = p.height_agl_m.empty() ? kNaN : p.height_agl_m[k];
    ControlVector cmd;
    for (int i = 0; i < kControlCount; ++i) cmd[i] = tr.controls[i] + p.du[i][k] + d_start.controls[i];
    plant::step(m, s, cmd, height);
    for (int i = 0; i < kControlCount; ++i) cmd[i] = tr.controls[i] + p.du_mid[i][k] + d_start.controls[i];
    plant::step(m, s, cmd, height);
    if (s.diverged) plant::reset(m, s, tr.state, tr.controls, 0, s.time_s);
  }
  // Trim residuals: recorded start minus the model's trim, as steady_s of samples.
  const double wt = std::sqrt(static_cast<double>(p.steady)) / o.trim_sigma_rad;
  double* tres = residuals + nc * p.n;
  // The record's trim is its start mean less the drift's offsets (u* = u0 - d_u, x* = y0 - d_att).
  for (int i = 0; i < kControlCount; ++i)
    tres[i] = huber((p.u0[i] - d_start.controls[i] - tr.controls[i]) * wt / 10.0) * 10.0;
  tres[4] = huber((p.y0[7] - d_start.theta - tr.state[sx::theta]) * wt / 10.0) * 10.0;
  tres[5] = huber((p.y0[6] - d_start.phi - tr.state[sx::phi]) * wt / 10.0) * 10.0;
  return true;
}

double mean_square(const std::vector<double>& r) {
  double s = 0;
  for (double v : r) s += v * v;
  return s / std::max<std::size_t>(1, r.size());
}

/// One model fit: the parameters of a set of effects, scaled to [0, 1] over their bounds.
struct Fit {
  std::vector<Effect> effects;
  std::vector<int> params;
  ExtensionValues ext{};
  double cost = 0.0;                 // mean squared residual
  std::vector<double> sigma;         // one-sigma per param (long-run variance of the segment scores)
  std::vector<double> sigma_independent;  // the same with the segments taken as independent
  std::vector<double> history_share;      // Covariance::history_share (NaN: not refined)
  Eigen::MatrixXd cov;               // covariance in the scaled units (empty: rank deficient or not refined)
  double channel_bic = 0.0;          // channel_bic() of the fitted values
  std::vector<double> channel_cost;  // mean square per compared channel at the fitted values
  int replays = 0;
};

struct Problem {
  const Prepared* prep;
  const VehicleConfig* base;
  const ValidationOptions* settings;
  ExtensionValues fixed;  // the values of everything not being fitted
  mutable int replays = 0;
  /// Weight of each compared channel's residuals in the fit (empty: 1 each; the trim residuals keep theirs).
  std::vector<double> channel_weight;
};

double physical(int param, double scaled_value) {
  const auto& i = extension_param_table()[param];
  return i.lower + std::clamp(scaled_value, 0.0, 1.0) * (i.upper - i.lower);
}

double scaled(int param, double value) {
  const auto& i = extension_param_table()[param];
  return std::clamp((value - i.lower) / (i.upper - i.lower), 0.0, 1.0);
}

struct ReplayFunctor {
  const Problem* pr;
  std::vector<int> params;
  bool operator()(double const* const* s, double* residuals) const {
    ExtensionValues ext = pr->fixed;
    for (std::size_t j = 0; j < params.size(); ++j) ext[params[j]] = physical(params[j], s[0][j]);
    ++pr->replays;
    replay(*pr->prep, *pr->base, ext, *pr->settings, residuals, nullptr);
    const int n = pr->prep->n;
    for (std::size_t c = 0; c < pr->channel_weight.size(); ++c)
      for (int k = 0; k < n; ++k) residuals[c * n + k] *= pr->channel_weight[c];
    return true;
  }
};

/// Below this RMS an input channel does not move (a servo's resolution, as the record's excitation check).
constexpr double kMinInputRms = 0.002;
/// Smallest gyro scale-factor error reported [-]: 2 %, a MEMS rate gyro's scale tolerance (1-3 %).
constexpr double kMinGyroScale = 0.02;

/// Whether the record moves the control channel a parameter acts through (always, for one without a channel).
bool excited(const Prepared& p, int param) {
  const int c = extension_param_table()[param].channel;
  return c < 0 || p.input_rms[c] >= kMinInputRms;
}

/// A point at `fraction` of a parameter's range.
double in_range(int param, double fraction) { return physical(param, fraction); }

/// Starting points of each effect's parameters (physical values), the best of which seeds Levenberg-Marquardt. They
/// cover each parameter's whole physical range; multiples of the base are added only where the base is not zero (a
/// base of 0, as Appendix A's literal E_MR = 0, is searched like any other).
std::vector<std::vector<double>> starts_for(Effect e, const ExtensionValues& nominal) {
  constexpr double kFractions[] = {0.05, 0.125, 0.25, 0.45, 0.75};
  switch (e) {
    case Effect::kTimeDelay: {
      std::vector<std::vector<double>> s;
      for (double d : {0.02, 0.06, 0.12, 0.2, 0.3}) s.push_back({d, d, d, d});
      return s;
    }
    case Effect::kActuatorLag: return {{0.02}, {0.06}, {0.12}, {0.2}};
    case Effect::kYawDamper: return {{0.05}, {0.15}, {0.3}, {0.6}};
    case Effect::kPayload: return {{2.0, 0.0, 0.0}, {8.0, 0.02, 0.05}, {15.0, 0.05, 0.1}};
    case Effect::kHingeOffset: {
      std::vector<std::vector<double>> s;
      for (double f : kFractions) s.push_back({in_range(ep::hinge_offset_m, f)});
      const double e0 = nominal[ep::hinge_offset_m];
      if (e0 > 0.0) s.insert(s.end(), {{e0 * 0.6}, {e0 * 1.4}, {e0 * 2.0}});
      return s;
    }
    case Effect::kFlybarMixing: {
      std::vector<std::vector<double>> s;
      const double k0 = nominal[ep::k_mr], b0 = nominal[ep::k_beta];
      if (k0 > 0.0 && b0 > 0.0)
        s = {{k0 * 0.8, b0}, {k0 * 1.2, b0}, {k0, b0 * 0.8}, {k0, b0 * 1.2}};
      for (double f : {0.2, 0.5, 0.8}) s.push_back({in_range(ep::k_mr, f), in_range(ep::k_beta, f)});
      return s;
    }
    case Effect::kControlPhase: return {{-30.0}, {-15.0}, {-5.0}, {5.0}, {15.0}, {30.0}};
    case Effect::kInputScale: return {{0.7, 0.7, 0.7, 0.7}, {0.85, 0.85, 0.85, 0.85}, {1.15, 1.15, 1.15, 1.15}, {1.3, 1.3, 1.3, 1.3}};
    case Effect::kSensorScale: return {{-0.15, -0.15, -0.15}, {-0.05, -0.05, -0.05}, {0.05, 0.05, 0.05}, {0.15, 0.15, 0.15}};
    case Effect::kInertia: {
      std::vector<std::vector<double>> s;
      for (double f : {0.7, 1.3, 1.8})
        s.push_back({nominal[ep::ix_kg_m2] * f, nominal[ep::iy_kg_m2] * f, nominal[ep::iz_kg_m2] * f});
      return s;
    }
    case Effect::kGroundEffect: return {{0.3}, {0.8}, {1.5}, {2.5}};
    case Effect::kRotorSpeed: {
      std::vector<std::vector<double>> s;
      for (double f : kFractions) s.push_back({in_range(ep::rotor_speed_rad_s, f)});
      s.push_back({in_range(ep::rotor_speed_rad_s, 0.95)});
      return s;
    }
    case Effect::kWind: return {{1.0, 0.0}, {-1.0, 0.0}, {0.0, 1.0}, {0.0, -1.0}, {3.0, 0.0}, {-3.0, 0.0}};
    default: return {};
  }
}

/// The grid search against local minima: the last effect's grid of starts (the others keep their values), then, for
/// an effect of several parameters, two coordinate-wise passes over nine points of each one's range. Moves `s` to
/// the best point found.
void search_starts(const Problem& pr, const Fit& f, const ExtensionValues& start_from, std::vector<double>& s) {
  const int k = static_cast<int>(f.params.size());
  ReplayFunctor probe{&pr, f.params};
  std::vector<double> res(pr.prep->residual_count);
  auto cost_at = [&](const std::vector<double>& sv) {
    const double* blocks[] = {sv.data()};
    probe(blocks, res.data());
    return mean_square(res);
  };
  const Effect e = f.effects.back();
  double best = cost_at(s);
  // The positions in f.params of the last effect's parameters (-1: left out, its channel never moves).
  const std::vector<int>& own = effect_info(e).params;
  std::vector<int> at(own.size(), -1);
  int off = k;
  for (std::size_t j = 0; j < own.size(); ++j)
    for (int q = 0; q < k; ++q)
      if (f.params[q] == own[j]) at[j] = q, off = std::min(off, q);
  for (const auto& st : starts_for(e, start_from)) {
    std::vector<double> trial = s;
    for (std::size_t j = 0; j < st.size(); ++j)
      if (at[j] >= 0) trial[at[j]] = scaled(own[j], st[j]);
    const double c = cost_at(trial);
    if (c < best) best = c, s = trial;
  }
  if (k - off > 1)
    for (int pass = 0; pass < 2; ++pass)
      for (int j = off; j < k; ++j)
        for (int g = 0; g <= 8; ++g) {
          std::vector<double> trial = s;
          trial[j] = (g + 0.5 * pass) / 8.5;
          const double c = cost_at(trial);
          if (c < best) best = c, s = trial;
        }
}

/// Covariance with correlated residuals. The residuals of a segment share the error of its re-initialised state,
/// across channels and in time: the segment is the block of a cluster-robust ("sandwich") covariance,
/// Cov = M^-1 W M^-1, M = J^T J, g_s = J_s^T e_s the score of segment s over every channel (Liang & Zeger 1986,
/// Biometrika 73; Morelli & Klein 1997, J. Guidance 20(6), for why white-noise Cramer-Rao bounds of output error are
/// too small). The segments are not independent either: the unmeasured states (control rotor, servos, damper) run
/// on across a re-initialisation, and a structural misfit leaves a residual coloured over many seconds. So W is the
/// long-run variance of the segment scores, Newey & West's (1987, Econometrica 55) Bartlett-weighted sum
/// W = S/(S-k) [G_0 + sum_{l=1..L} (1 - l/(L+1)) (G_l + G_l^T)], G_l = sum_s g_s g_{s-l}^T, with the lag fixed in
/// advance by their automatic rule L = floor(4 (S/100)^(2/9)) (Newey & West 1994, Rev. Econ. Stud. 61; L = 2 for
/// S = 10, 3 for S = 30), at least 1; S/(S-k) the small-sample correction (MacKinnon & White 1985). The six trim
/// residuals share the steady start: one block more, independent of the rest. With white residuals it tends to
/// sigma^2 M^-1. One-sigma per parameter in physical units, and the covariance in the scaled [0, 1] units; NaN when
/// rank deficient. `independent`: the same with L = 0 and S/(S-1) (the segments taken as independent, as before
/// issue 13), for comparison.
struct Covariance {
  std::vector<double> sigma, sigma_independent;
  // Per parameter, the share of its estimate that the time histories carry, (M^-1 M_h)_jj (the rest the six trim
  // residuals': Finding::history_information_share).
  std::vector<double> history_share;
  Eigen::MatrixXd scaled;  // in the [0, 1] units of the fit
};

Covariance cluster_covariance(ceres::Problem& problem, const Prepared& pp, const std::vector<int>& params) {
  const int k = static_cast<int>(params.size()), nres = pp.residual_count;
  Covariance out;
  out.sigma.assign(k, kNaN);
  out.sigma_independent.assign(k, kNaN);
  out.history_share.assign(k, kNaN);
  double cost_eval = 0.0;
  std::vector<double> e;
  ceres::CRSMatrix jac;
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = false;
  if (!problem.Evaluate(eo, &cost_eval, &e, nullptr, &jac) || static_cast<int>(e.size()) != nres) return out;
  Eigen::MatrixXd jd = Eigen::MatrixXd::Zero(nres, k);
  for (int r = 0; r < jac.num_rows; ++r)
    for (int q = jac.rows[r]; q < jac.rows[r + 1]; ++q) jd(r, jac.cols[q]) = jac.values[q];
  const Eigen::MatrixXd m = jd.transpose() * jd;
  const int n = pp.n, channels = static_cast<int>(pp.compared.size());
  std::vector<Eigen::VectorXd> scores;
  for (int s0 = 0; s0 < n; s0 += pp.segment) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(k);
    for (int c = 0; c < channels; ++c)
      for (int t = s0; t < std::min(n, s0 + pp.segment); ++t) g += jd.row(c * n + t).transpose() * e[c * n + t];
    scores.push_back(g);
  }
  const int segs = static_cast<int>(scores.size());
  Eigen::MatrixXd w0 = Eigen::MatrixXd::Zero(k, k);
  for (const auto& g : scores) w0 += g * g.transpose();
  const int lags = std::max(1, static_cast<int>(std::floor(4.0 * std::pow(segs / 100.0, 2.0 / 9.0))));
  Eigen::MatrixXd w = w0;
  for (int l = 1; l <= lags && l < segs; ++l) {
    Eigen::MatrixXd gl = Eigen::MatrixXd::Zero(k, k);
    for (int s = l; s < segs; ++s) gl += scores[s] * scores[s - l].transpose();
    w += (1.0 - l / (lags + 1.0)) * (gl + gl.transpose());
  }
  Eigen::MatrixXd wi = w0;
  if (segs > 1) wi *= static_cast<double>(segs) / (segs - 1);
  if (segs > k) w *= static_cast<double>(segs) / (segs - k);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(k);
  for (int i = channels * n; i < nres; ++i) g += jd.row(i).transpose() * e[i];
  w += g * g.transpose();
  wi += g * g.transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (k > 0 && sv[0] > 0.0 && sv[k - 1] > 1e-12 * sv[0]) {
    const Eigen::MatrixXd minv = svd.matrixV() * sv.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
    out.scaled = minv * w * minv;
    const Eigen::MatrixXd ci = minv * wi * minv;
    // The estimate is M^-1 (J_h^T r_h + J_t^T r_t): a bias b_j of the histories' own estimate of parameter j reaches
    // the fit as (M^-1 M_h)_jj b_j, M_h = J_h^T J_h over the compared histories (the trim residuals taken unbiased).
    const Eigen::MatrixXd jh = jd.topRows(channels * n);
    const Eigen::MatrixXd through = minv * (jh.transpose() * jh);
    for (int j = 0; j < k; ++j) out.history_share[j] = std::clamp(through(j, j), 0.0, 1.0);
    const auto& t = extension_param_table();
    for (int j = 0; j < k; ++j) {
      const double range = t[params[j]].upper - t[params[j]].lower;
      if (out.scaled(j, j) >= 0) out.sigma[j] = std::sqrt(out.scaled(j, j)) * range;
      if (ci(j, j) >= 0) out.sigma_independent[j] = std::sqrt(ci(j, j)) * range;
    }
  }
  return out;
}

/// Mean square of each compared channel's residuals (the trim residuals left out).
std::vector<double> channel_costs(const Prepared& prep, const std::vector<double>& res) {
  std::vector<double> c(prep.compared.size(), 0.0);
  for (std::size_t i = 0; i < c.size(); ++i) {
    for (int k = 0; k < prep.n; ++k) c[i] += res[i * prep.n + k] * res[i * prep.n + k];
    c[i] /= prep.n;
  }
  return c;
}

/// BIC of a fit with one unknown noise variance per compared channel: -2 log L profiled over each channel's variance,
/// sum_c n log J_c (J_c the channel's mean square), plus the trim residuals' squares (their weight is known) and
/// k log N. This is the output-error likelihood with a diagonal measurement-noise covariance that is estimated, not
/// known (Maine & Iliff, NASA RP-1168, 1986). Where every channel is fitted to its noise it ranks fits as bic() does; where one
/// channel keeps a misfit no candidate explains, that channel weighs by its relative change, not its absolute one,
/// so an effect cannot win by shaving a structural misfit at the price of channels that were at the noise.
double channel_bic(const Prepared& p, const std::vector<double>& jc, const std::vector<double>& res, int k) {
  double b = 0.0;
  for (double j : jc) b += p.n * std::log(std::max(j, 1e-300));
  for (std::size_t i = jc.size() * p.n; i < res.size(); ++i) b += res[i] * res[i];
  return b + k * std::log(static_cast<double>(p.residual_count));
}

/// Fits the parameters of `effects` from `start_from`: the grid search first when `multi_start`, then bounded
/// Levenberg-Marquardt when `refine` (screening only without: the best of the grid, no uncertainty).
Fit fit_effects(const Problem& pr_in, const std::vector<Effect>& effects, const ExtensionValues& start_from,
                bool multi_start, bool refine = true) {
  Problem pr = pr_in;
  pr.fixed = start_from;
  Fit f;
  f.effects = effects;
  for (Effect e : effects)
    for (int j : effect_info(e).params)
      if (excited(*pr.prep, j)) f.params.push_back(j);
  const int k = static_cast<int>(f.params.size());
  const int nres = pr.prep->residual_count;
  std::vector<double> s(k);
  for (int j = 0; j < k; ++j) s[j] = scaled(f.params[j], start_from[f.params[j]]);
  if (multi_start && k > 0) search_starts(pr, f, start_from, s);
  f.ext = start_from;
  if (!refine || k == 0) {
    for (int j = 0; j < k; ++j) f.ext[f.params[j]] = physical(f.params[j], s[j]);
    std::vector<double> res(nres);
    const double* blocks[] = {s.data()};
    ReplayFunctor{&pr, f.params}(blocks, res.data());
    f.cost = mean_square(res);
    f.channel_cost = channel_costs(*pr.prep, res);
    f.channel_bic = channel_bic(*pr.prep, f.channel_cost, res, k);
    f.sigma.assign(k, kNaN);
    f.sigma_independent.assign(k, kNaN);
    f.history_share.assign(k, kNaN);
    f.replays = pr.replays;
    return f;
  }
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 2e-3;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<ReplayFunctor, ceres::FORWARD>(
      new ReplayFunctor{&pr, f.params}, ceres::TAKE_OWNERSHIP, nd);
  cost->AddParameterBlock(k);
  cost->SetNumResiduals(nres);
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, s.data());
  for (int j = 0; j < k; ++j) {
    problem.SetParameterLowerBound(s.data(), j, 0.0);
    problem.SetParameterUpperBound(s.data(), j, 1.0);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = pr.settings->max_iterations;
  so.function_tolerance = 1e-5;
  so.parameter_tolerance = 1e-5;
  so.num_threads = 1;
  // No projected line search: with bounds Ceres runs one after every trust-region step, and its cubic
  // interpolation evaluates the gradient, k + 1 replays, at each trial point. That was 4.5 Jacobians per LM
  // iteration, 71 % of validate's replays on an input_scale record (2929 -> 843). A step that crosses a bound is
  // still projected onto it, in ParameterBlock::Plus.
  so.max_num_line_search_step_size_iterations = 0;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  for (int j = 0; j < k; ++j) f.ext[f.params[j]] = physical(f.params[j], s[j]);
  f.cost = 2.0 * summary.final_cost / nres;
  Covariance cv = cluster_covariance(problem, *pr.prep, f.params);
  f.sigma = std::move(cv.sigma);
  f.sigma_independent = std::move(cv.sigma_independent);
  f.history_share = std::move(cv.history_share);
  f.cov = std::move(cv.scaled);
  std::vector<double> res(nres);
  replay(*pr.prep, *pr.base, f.ext, *pr.settings, res.data(), nullptr);
  if (!pr.channel_weight.empty()) f.cost = mean_square(res);  // unweighted, as every other fit's
  f.channel_cost = channel_costs(*pr.prep, res);
  f.channel_bic = channel_bic(*pr.prep, f.channel_cost, res, k);
  f.replays = pr.replays + 1;
  return f;
}

/// One step of Maine & Iliff's relaxation (NASA RP-1168, 1986: output error with the measurement-noise covariance
/// estimated): `f` refitted from its values with each misfit channel's residuals (J_c > misfit_channel_cost, J_c
/// the channel's mean square at `f` in units of the record's noise) weighted by 1/sqrt(J_c), the others by 1 (taken
/// as at the noise). The fixed point of the iteration minimises channel_bic()'s sum_c n ln J_c over the misfit
/// channels, the criterion the selection ranks by; its covariance (cluster_covariance on the weighted residuals) is
/// that of this estimator, not the pooled one's, whose scores a structural misfit of one channel (the yaw rate of a
/// model with another yaw mode) can dominate. Returns `f` itself when no channel is misfit (its replays then 0).
Fit relaxed_fit(const Problem& pr_in, const Fit& f) {
  Problem pr = pr_in;
  pr.channel_weight.assign(f.channel_cost.size(), 1.0);
  bool weighted = false;
  for (std::size_t c = 0; c < f.channel_cost.size(); ++c)
    if (f.channel_cost[c] > pr.settings->misfit_channel_cost)
      pr.channel_weight[c] = 1.0 / std::sqrt(f.channel_cost[c]), weighted = true;
  if (!weighted) {
    Fit same = f;
    same.replays = 0;
    return same;
  }
  return fit_effects(pr, f.effects, f.ext, false);
}

double bic(double cost, int n, int k) { return n * std::log(std::max(cost, 1e-300)) + k * std::log(double(n)); }

// ---------------------------------------------------------------------------------------------------- frequency

struct Spectra {
  std::vector<double> freq_hz;
  std::vector<std::complex<double>> h;
  std::vector<double> coherence;
};

/// Welch estimate of the response of y to x (Hann windows, 50 % overlap), between f_lo and f_hi.
Spectra welch(const std::vector<double>& x, const std::vector<double>& y, int from, double dt, double f_lo,
              double f_hi) {
  Spectra s;
  const int n = static_cast<int>(x.size()) - from;
  int len = 1;
  while (len * 2 <= n / 2 && len * 2 * dt <= 20.0) len *= 2;
  if (len < 32) return s;
  std::vector<double> w(len);
  for (int i = 0; i < len; ++i) w[i] = 0.5 - 0.5 * std::cos(kTwoPi * i / len);
  const int bins = len / 2;
  std::vector<std::complex<double>> gxy(bins, 0.0);
  std::vector<double> gxx(bins, 0.0), gyy(bins, 0.0);
  int segments = 0;
  for (int start = from; start + len <= static_cast<int>(x.size()); start += len / 2, ++segments) {
    double mx = 0, my = 0;
    for (int i = 0; i < len; ++i) mx += x[start + i], my += y[start + i];
    mx /= len, my /= len;
    for (int b = 1; b < bins; ++b) {
      const double f = b / (len * dt);
      if (f < f_lo || f > f_hi) continue;
      std::complex<double> X = 0, Y = 0;
      for (int i = 0; i < len; ++i) {
        const std::complex<double> e = std::polar(1.0, -kTwoPi * b * i / len);
        X += w[i] * (x[start + i] - mx) * e;
        Y += w[i] * (y[start + i] - my) * e;
      }
      gxy[b] += std::conj(X) * Y;
      gxx[b] += std::norm(X);
      gyy[b] += std::norm(Y);
    }
  }
  if (segments < 2) return s;
  for (int b = 1; b < bins; ++b) {
    const double f = b / (len * dt);
    if (f < f_lo || f > f_hi || gxx[b] <= 0 || gyy[b] <= 0) continue;
    s.freq_hz.push_back(f);
    s.h.push_back(gxy[b] / gxx[b]);
    s.coherence.push_back(std::norm(gxy[b]) / (gxx[b] * gyy[b]));
  }
  return s;
}

/// Frequency response of an analysis state to a command of the plant about its trim: plant::frequency_response (the
/// airframe in the air and ground effect that follow the state, the servos' exact transfer functions, the yaw
/// damper's loop closed), and for a rate the gyros' response on top (distortion and first-order low-pass).
std::vector<std::complex<double>> model_response(const plant::PlantModel& m, const plant::PlantTrim& pt, int control,
                                                 int state, const std::vector<double>& freq_hz) {
  const StateSelection states = analysis_states(m.airframe.options);
  auto position = [&](int s) {
    for (int i = 0; i < states.count; ++i)
      if (states.index[i] == s) return i;
    return -1;
  };
  std::vector<double> w(freq_hz.size());
  for (std::size_t k = 0; k < w.size(); ++k) w[k] = kTwoPi * freq_hz[k];
  auto complex_response = [&](int s) {
    const FrequencyResponse fr = plant::frequency_response(m, pt, control, position(s), w);
    std::vector<std::complex<double>> h(w.size());
    for (std::size_t k = 0; k < w.size(); ++k) h[k] = std::polar(std::pow(10.0, fr.gain_db[k] / 20.0), fr.phase_deg[k] * kPi / 180.0);
    return h;
  };
  if (position(state) < 0) return {};
  if (state != sx::p && state != sx::q && state != sx::r) return complex_response(state);
  const auto& gyro = m.config.sections.sensors.gyro;
  const Eigen::Matrix3d distortion = gyro_distortion(gyro);
  const double tau = gyro_time_constant_s(gyro.lowpass_cutoff_hz);
  std::array<std::vector<std::complex<double>>, 3> rates;
  for (int b = 0; b < 3; ++b)
    if (distortion(state - sx::p, b) != 0.0) rates[b] = complex_response(sx::p + b);
  std::vector<std::complex<double>> out(w.size(), 0.0);
  for (std::size_t k = 0; k < w.size(); ++k) {
    for (int b = 0; b < 3; ++b)
      if (!rates[b].empty()) out[k] += distortion(state - sx::p, b) * rates[b][k];
    out[k] /= 1.0 + std::complex<double>(0.0, w[k] * tau);
  }
  return out;
}

double unwrap_deg(double phase_deg, double reference_deg) {
  while (phase_deg - reference_deg > 180.0) phase_deg -= 360.0;
  while (phase_deg - reference_deg < -180.0) phase_deg += 360.0;
  return phase_deg;
}

/// CIFER-style cost over bins with coherence >= 0.6 (Tischler & Remple Eq. 12.2).
double cifer_cost(const Spectra& m, const std::vector<std::complex<double>>& c, int* bins) {
  double j = 0;
  int used = 0;
  for (std::size_t i = 0; i < m.h.size() && i < c.size(); ++i) {
    if (m.coherence[i] < 0.6 || std::abs(c[i]) <= 0 || std::abs(m.h[i]) <= 0) continue;
    const double wg = std::pow(1.58 * (1.0 - std::exp(-m.coherence[i])), 2);
    const double dg = 20 * std::log10(std::abs(m.h[i]) / std::abs(c[i]));
    const double dp = std::arg(m.h[i] / c[i]) * 180.0 / kPi;
    j += wg * (dg * dg + 0.01745 * dp * dp);
    ++used;
  }
  if (bins) *bins = used;
  return used ? 20.0 * j / used : kNaN;
}

struct FodFunctor {
  const std::vector<double>* w;
  const std::vector<std::complex<double>>* h;
  const std::vector<double>* weight;
  template <typename T>
  bool operator()(const T* x, T* res) const {
    // H = b exp(-jw T_d) / (jw - a), residual in log-magnitude and phase (radians).
    for (std::size_t i = 0; i < w->size(); ++i) {
      const double wi = (*w)[i];
      const T a = x[0], b = x[1], td = x[2];
      const T den_re = -a, den_im = T(wi);
      const T mag = b / ceres::sqrt(den_re * den_re + den_im * den_im);
      const T ph = -T(wi) * td - ceres::atan2(den_im, den_re);
      const double mm = std::abs((*h)[i]);
      double mp = std::arg((*h)[i]);
      const double sg = (*weight)[i];
      res[2 * i] = sg * (ceres::log(ceres::abs(mag)) - std::log(mm));
      // Phase difference wrapped into (-pi, pi].
      T d = ph - T(mp);
      d = ceres::atan2(ceres::sin(d), ceres::cos(d));
      res[2 * i + 1] = sg * d;
    }
    return true;
  }
};

/// Fits b exp(-s T_d)/(s - a) to the coherent bins up to 2 Hz (Table 7.2). false when fewer than 3 bins.
bool fit_first_order_delay(const std::vector<double>& freq_hz, const std::vector<std::complex<double>>& h,
                           const std::vector<double>& coherence, double& a, double& b, double& td) {
  std::vector<double> w, weight;
  std::vector<std::complex<double>> hh;
  for (std::size_t i = 0; i < freq_hz.size(); ++i)
    if (freq_hz[i] <= 2.0 && coherence[i] >= 0.6 && std::abs(h[i]) > 0) {
      w.push_back(kTwoPi * freq_hz[i]);
      hh.push_back(h[i]);
      weight.push_back(1.58 * (1.0 - std::exp(-coherence[i])));
    }
  if (w.size() < 3) return false;
  double best = std::numeric_limits<double>::infinity();
  double xb[3] = {-1, 1, 0};
  for (double a0 : {-0.5, -3.0, -10.0})
    for (double t0 : {0.0, 0.1, 0.25}) {
      const double sgn = std::cos(std::arg(hh[0]) + w[0] * t0 + std::atan2(w[0], -a0)) >= 0 ? 1.0 : -1.0;
      double x[3] = {a0, sgn * std::abs(hh[0]) * std::hypot(w[0], a0), t0};
      ceres::Problem problem;
      auto* c = new ceres::AutoDiffCostFunction<FodFunctor, ceres::DYNAMIC, 3>(new FodFunctor{&w, &hh, &weight},
                                                                               static_cast<int>(2 * w.size()));
      problem.AddResidualBlock(c, nullptr, x);
      problem.SetParameterUpperBound(x, 0, 5.0);
      problem.SetParameterLowerBound(x, 0, -50.0);
      problem.SetParameterLowerBound(x, 2, 0.0);
      problem.SetParameterUpperBound(x, 2, 1.0);
      ceres::Solver::Options so;
      so.max_num_iterations = 50;
      so.logging_type = ceres::SILENT;
      ceres::Solver::Summary sum;
      ceres::Solve(so, &problem, &sum);
      if (sum.final_cost < best) best = sum.final_cost, std::copy(x, x + 3, xb);
    }
  a = xb[0], b = xb[1], td = xb[2];
  return true;
}

double theil(const std::vector<double>& y, const std::vector<double>& m) {
  double se = 0, sy = 0, sm = 0;
  for (std::size_t k = 0; k < y.size(); ++k) se += (y[k] - m[k]) * (y[k] - m[k]), sy += y[k] * y[k], sm += m[k] * m[k];
  const double den = std::sqrt(sy / y.size()) + std::sqrt(sm / y.size());
  return den > 0 ? std::sqrt(se / y.size()) / den : 0.0;
}

std::string fmt(double v, int precision = 3) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

// ------------------------------------------------------------------------------------------------ validate's steps

/// Step 1: the record on the analysis grid. Empty when it can carry a verdict, else why not.
std::string prepare_checked(const FlightRecord& record, const ValidationOptions& o, Prepared& prep) {
  if (std::string why = check_record(record); !why.empty()) return why;
  prep = prepare_record(record, o);
  if (prep.n < prep.steady + 2 * prep.segment) return "record too short for the steady start and two output-error segments";
  // Excitation: an input after the steady start must move by more than a servo's resolution (0.002 rad).
  double excitation = 0;
  for (int i = 0; i < kControlCount; ++i) excitation = std::max(excitation, prep.input_rms[i]);
  if (excitation < kMinInputRms)
    return "no excitation: the inputs never move more than 0.002 rad RMS from their start over a segment";
  return {};
}

/// Step 2: data compatibility, the sensor side before any model is fitted. A gyro bias, scale factor or lag that
/// differs from the base's by more than 5 sigma (and 0.003 rad/s, 0.02, 4 ms and half a sample) is a finding,
/// written into `ext`.
Compatibility sensor_side(const FlightRecord& record, const Prepared& grid, const ValidationOptions& o,
                          const ExtensionValues& nominal, ExtensionValues& ext, std::vector<Finding>& findings) {
  // The kinematic fit integrates the rates: on the record's own samples when they are finer than the analysis grid
  // (at 0.02 s the trapezoid misses the fast part of a 100 Hz record's roll rate, docs/validation.md seventh part).
  std::optional<Prepared> fine;
  if (grid.record_dt_s < o.grid_dt_s - 1e-9) {
    ValidationOptions at_record = o;
    at_record.grid_dt_s = grid.record_dt_s;
    fine = prepare_record(record, at_record, &grid.pickup);
  }
  const Prepared& prep = fine ? *fine : grid;
  const double tau0 = gyro_time_constant_s(nominal[ep::sensor_cutoff_hz]);
  GyroModel base_gyro;
  base_gyro.bias_rad_s << nominal[ep::bias_p_rad_s], nominal[ep::bias_q_rad_s], nominal[ep::bias_r_rad_s];
  base_gyro.time_constant_s = tau0;
  base_gyro.scale << nominal[ep::gyro_scale_p], nominal[ep::gyro_scale_q], nominal[ep::gyro_scale_r];
  const Compatibility comp = check_compatibility(prep, base_gyro);
  if (!comp.valid) return comp;
  const int m = comp.windows * (prep.dy[8].empty() ? 2 : 3);
  auto add_sensor = [&](Effect e, int kpar) {
    Finding f;
    f.effect = e;
    f.name = effect_info(e).name;
    f.cost_before = comp.cost_before;
    // Each sensor effect is credited with the whole fit's cost (the two are fitted together).
    f.cost_after = comp.cost_after;
    f.gain = 1.0 - comp.cost_after / comp.cost_before;
    f.delta_bic = bic(comp.cost_before, m, 0) - bic(comp.cost_after, m, kpar);
    findings.push_back(f);
    return &findings.back();
  };
  bool bias = false;
  for (int i = 0; i < 3; ++i) {
    const double d = std::abs(comp.bias_rad_s[i] - nominal[ep::bias_p_rad_s + i]);
    bias = bias || (d > 5 * comp.bias_sigma_rad_s[i] && d > 0.003);
  }
  // A scale factor off the base's by more than 5 sigma and 2 % (a MEMS rate gyro's scale tolerance is 1-3 %).
  bool scale = false;
  for (int i = 0; i < 3; ++i) {
    const double d = std::abs(comp.scale[i] - nominal[ep::gyro_scale_p + i]);
    scale = scale || (comp.scale_identifiable[i] && d > 5 * comp.scale_sigma[i] && d > kMinGyroScale);
  }
  const double dtau = std::abs(comp.filter_time_constant_s - tau0);
  // A lag shorter than half the record's sample interval shifts no sample (the record's timing resolution,
  // kResolvedSampleFraction): at 10 Hz a 5.8 ms lag came out at 6.4 jackknife sigmas on a nominal independent record
  // (47736305, docs/validation.md eighth part).
  const double min_tau = std::max(0.004, kResolvedSampleFraction * grid.record_dt_s);
  const bool filter = dtau > 5 * comp.filter_sigma_s && dtau > min_tau && comp.filter_time_constant_s > 0.004;
  if (bias) {
    const char* keys[] = {"bias_p_rad_s", "bias_q_rad_s", "bias_r_rad_s"};
    Finding* f = add_sensor(Effect::kSensorBias, 3);
    for (int i = 0; i < 3; ++i) {
      ext[ep::bias_p_rad_s + i] = comp.bias_rad_s[i];
      f->parameters.push_back({keys[i], comp.bias_rad_s[i]});
      f->uncertainty.push_back({keys[i], comp.bias_sigma_rad_s[i]});
    }
    f->evidence = "data compatibility: the integrated Euler kinematics of the measured rates drift from the measured "
                  "attitudes by a constant rate (p, q, r bias " + fmt(comp.bias_rad_s[0]) + ", " +
                  fmt(comp.bias_rad_s[1]) + ", " + fmt(comp.bias_rad_s[2]) +
                  " rad/s); a sensor-side effect, the vehicle model is not at fault";
  }
  if (scale) {
    const char* keys[] = {"scale_p", "scale_q", "scale_r"};
    Finding* f = add_sensor(Effect::kSensorScale, comp.scale_identifiable[2] ? 3 : 2);
    std::string values;
    for (int i = 0; i < 3; ++i) {
      // As on the vehicle side, a sigma above max_sigma_fraction of the range is no estimate (an axis the record
      // barely moves, or a coarse record whose trapezoid misses the rate's fast part); without a heading r's scale
      // is none either. Such a scale stays at the base's value.
      const auto& info = extension_param_table()[ep::gyro_scale_p + i];
      const double range = info.upper - info.lower;
      const std::string why =
          !comp.scale_identifiable[i]
              ? "the record has no heading (psi) channel: r's scale shows in the attitudes only through their "
                "small-angle coupling, so it is held at the base's value"
          : comp.scale_sigma[i] > o.max_sigma_fraction * range
              ? "Fisher information too small: one sigma " + fmt(comp.scale_sigma[i]) + " is more than " +
                    fmt(100 * o.max_sigma_fraction, 2) + " % of its range " + fmt(range)
              : std::string();
      if (!why.empty()) {
        f->parameters.push_back({keys[i], kNaN});
        f->uncertainty.push_back({keys[i], kNaN});
        f->not_identifiable.push_back({keys[i], why});
        continue;
      }
      ext[ep::gyro_scale_p + i] = comp.scale[i];
      f->parameters.push_back({keys[i], comp.scale[i]});
      f->uncertainty.push_back({keys[i], comp.scale_sigma[i]});
      values += (values.empty() ? "" : ", ") + fmt(comp.scale[i]);
    }
    f->evidence = "data compatibility: the Euler kinematics of the measured rates overshoot or undershoot the "
                  "measured attitude changes in proportion (p, q, r scale error " + values +
                  "); a sensor-side effect, the vehicle model is not at fault";
  }
  if (filter) {
    const double fc = 1.0 / (kTwoPi * comp.filter_time_constant_s);
    ext[ep::sensor_cutoff_hz] = fc;
    Finding* f = add_sensor(Effect::kSensorFilter, 1);
    f->parameters.push_back({"cutoff_hz", fc});
    f->uncertainty.push_back({"cutoff_hz", fc * comp.filter_sigma_s / comp.filter_time_constant_s});
    f->parameters.push_back({"time_constant_s", comp.filter_time_constant_s});
    f->uncertainty.push_back({"time_constant_s", comp.filter_sigma_s});
    f->evidence = "data compatibility: the measured rates lag the rate of change of the measured attitudes by " +
                  fmt(comp.filter_time_constant_s * 1000) + " ms (first-order gyro filter at " + fmt(fc) +
                  " Hz); a sensor-side effect";
  }
  return comp;
}

/// The vehicle-side candidates to fit. Ground effect is a function of the height above ground: without a height
/// channel, or without height changes near the ground, it is a collective trim offset by another name, and is not
/// fitted (listed in `not_identifiable` with the reason).
std::vector<Effect> vehicle_candidates(const Prepared& prep, const VehicleConfig& base, const ValidationOptions& o,
                                       std::vector<UnidentifiableEffect>& not_identifiable) {
  std::vector<Effect> candidates = o.candidates;
  if (candidates.empty())
    for (const auto& info : effect_table()) candidates.push_back(info.effect);
  candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                  [](Effect e) { return effect_info(e).sensor_side; }),
                   candidates.end());
  // An effect that acts only through inputs the record never moves cannot show.
  candidates.erase(std::remove_if(candidates.begin(), candidates.end(),
                                  [&](Effect e) {
                                    for (int j : effect_info(e).params)
                                      if (excited(prep, j)) return false;
                                    not_identifiable.push_back({effect_info(e).name, "none of its input channels moves"});
                                    return true;
                                  }),
                   candidates.end());
  if (std::find(candidates.begin(), candidates.end(), Effect::kGroundEffect) == candidates.end()) return candidates;
  std::string why;
  if (prep.height_agl_m.empty()) {
    why = "the record has no h_agl channel (height above ground)";
  } else {
    // The image term (R/4z)^2 of Cheeseman-Bennett (k = 1, hover) along the record: its spread tells the effect apart.
    const Model airframe = build_model(base.airframe, base.sections.model);
    double lo = 1e9, hi = -1e9;
    for (double h : prep.height_agl_m) {
      const double image2 =
          1.0 - 1.0 / ground_effect_thrust_ratio(h + airframe.hub.above_m, airframe.main_rotor.radius_m);
      lo = std::min(lo, image2), hi = std::max(hi, image2);
    }
    // 0.5 % of thrust for k = 1: about the trim-collective resolution of a 2 s steady start.
    if (hi < 0.005) why = "the record never comes near the ground (hub above 3 rotor radii)";
    else if (hi - lo < 0.005)
      why = "the height above ground hardly changes (ground effect varies by " + fmt(100 * (hi - lo), 2) +
            " % of thrust): indistinguishable from a collective trim offset";
  }
  if (!why.empty()) {
    not_identifiable.push_back({"ground_effect", why});
    candidates.erase(std::remove(candidates.begin(), candidates.end(), Effect::kGroundEffect), candidates.end());
  }
  return candidates;
}

/// An effect as it entered the model: the fit with it, the cost before it and its BIC gain.
struct Step {
  Fit fit;
  double cost_before;
  Effect added;
  double dbic;
};

/// A rival of an accepted effect: the accepted set with that effect replaced by another candidate (or, when the set
/// has more than one, without it: `removed`), refitted.
struct Rival {
  Effect replaced, by;
  bool removed;
  Fit fit;
};

/// The state of the selection: the effects accepted, the current fit, every candidate's single fit, the steps.
struct Selection {
  std::vector<Effect> selected;
  Fit current;
  std::vector<Fit> singles;
  std::vector<Step> steps;
  std::vector<Rival> rivals;  // the final set with each effect replaced (swap_step)
  SelectionStop stop;         // why forward selection ended
  double baseline_channel_bic = 0.0;
  int replays = 1;
};

std::vector<Fit> ranked_by_bic(std::vector<Fit> fits) {
  std::sort(fits.begin(), fits.end(), [](const Fit& a, const Fit& b) { return a.channel_bic < b.channel_bic; });
  return fits;
}

/// Step 3, screening: every candidate alone on its grid of starts. Refinement: Levenberg-Marquardt from the best
/// `refine_candidates` of them.
std::vector<Fit> screen_and_refine(const Problem& pr, const std::vector<Effect>& candidates, const ExtensionValues& ext,
                                   const ValidationOptions& o) {
  std::vector<Fit> fits(candidates.size());
  parallel_for(o.threads, candidates.size(), [&](std::size_t i) { fits[i] = fit_effects(pr, {candidates[i]}, ext, true, false); });
  std::vector<std::size_t> order(fits.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return fits[a].channel_bic < fits[b].channel_bic; });
  order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(std::max(1, o.refine_candidates))));
  parallel_for(o.threads, order.size(), [&](std::size_t i) {
    const std::size_t q = order[i];
    const int screened = fits[q].replays;
    fits[q] = fit_effects(pr, fits[q].effects, fits[q].ext, false, true);
    fits[q].replays += screened;
  });
  return fits;
}

/// A second (third, ...) effect: the best remaining single-fit candidates fitted jointly with the accepted ones,
/// each from its single fit.
std::vector<Fit> next_effect_fits(const Problem& pr, const Selection& sel, const ValidationOptions& o) {
  std::vector<Effect> trial;
  for (const Fit& f : ranked_by_bic(sel.singles))
    if (std::find(sel.selected.begin(), sel.selected.end(), f.effects.back()) == sel.selected.end() &&
        static_cast<int>(trial.size()) < o.combination_candidates)
      trial.push_back(f.effects.back());
  std::vector<Fit> fits(trial.size());
  parallel_for(o.threads, trial.size(), [&](std::size_t i) {
    const Effect e = trial[i];
    std::vector<Effect> set = sel.selected;
    set.push_back(e);
    ExtensionValues start = sel.current.ext;
    for (const Fit& s : sel.singles)
      if (s.effects.back() == e)
        for (int j : effect_info(e).params) start[j] = s.ext[j];
    fits[i] = fit_effects(pr, set, start, false, true);
  });
  return fits;
}

/// Upper quantile of chi^2 with k degrees of freedom at the tail probability of a two-sided z-sigma normal: z^2 for
/// k = 1, else the Wilson-Hilferty cube (1931; e.g. Johnson, Kotz & Balakrishnan, Eq. 18.24) with the one-sided
/// normal quantile of that probability.
double chi2_quantile_sigma(int k, double z) {
  if (k <= 1) return z * z;
  // One-sided normal quantile of the two-sided z tail, 2 Q(z): Q^-1(2 Q(z)), by bisection on erfc.
  const double tail = std::erfc(z / std::sqrt(2.0));
  double lo = 0.0, hi = z;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(mid / std::sqrt(2.0)) > tail ? lo : hi) = mid;
  }
  const double zz = 0.5 * (lo + hi), a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + zz * std::sqrt(a), 3);
}

/// Robust Wald statistic of the last effect of `f` against the values it started from (the base's):
/// d^T C^-1 d over its fitted parameters, C their block of the long-run-variance covariance (scaled units). -1 when
/// there is no covariance (rank deficient): the record gives no confidence in it.
double wald_statistic(const Fit& f, const ExtensionValues& before, int* dof) {
  const std::vector<int>& own = effect_info(f.effects.back()).params;
  std::vector<int> at;
  for (std::size_t q = 0; q < f.params.size(); ++q)
    if (std::find(own.begin(), own.end(), f.params[q]) != own.end()) at.push_back(static_cast<int>(q));
  *dof = static_cast<int>(at.size());
  if (at.empty() || f.cov.rows() != static_cast<int>(f.params.size())) return -1.0;
  const int m = *dof;
  Eigen::MatrixXd c(m, m);
  Eigen::VectorXd d(m);
  for (int i = 0; i < m; ++i) {
    const int j = f.params[at[i]];
    d[i] = scaled(j, f.ext[j]) - scaled(j, before[j]);
    for (int q = 0; q < m; ++q) c(i, q) = f.cov(at[i], at[q]);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(c, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (!(sv[0] > 0.0) || sv[m - 1] <= 1e-12 * sv[0]) return -1.0;
  const Eigen::VectorXd y = svd.matrixU().transpose() * d;
  return y.cwiseProduct(sv.cwiseInverse()).dot(y);
}

/// Greedy forward selection on BIC with a minimum gain: the first round's candidates alone, then further effects
/// while the cost left is above `combination_cost`.
void forward_selection(const Problem& pr, const std::vector<Effect>& candidates, const ValidationOptions& o,
                       double baseline, Selection& sel, std::vector<CandidateFit>& ranked) {
  for (int round = 0; round < o.max_effects; ++round) {
    const std::vector<Fit> fits = round == 0 ? screen_and_refine(pr, candidates, sel.current.ext, o)
                                             : next_effect_fits(pr, sel, o);
    for (const Fit& f : fits) sel.replays += f.replays;
    if (round == 0) {
      sel.singles = fits;
      for (const Fit& f : fits)
        ranked.push_back({effect_info(f.effects.back()).name, f.cost, 1.0 - f.cost / baseline,
                          sel.baseline_channel_bic - f.channel_bic});
      std::sort(ranked.begin(), ranked.end(),
                [](const CandidateFit& a, const CandidateFit& b) { return a.delta_bic > b.delta_bic; });
    }
    const Fit* best = nullptr;
    for (const Fit& f : fits)
      if (!best || f.channel_bic < best->channel_bic) best = &f;
    if (!best) {
      sel.stop = {"no_candidate", "", "no candidate left to fit"};
      return;
    }
    const std::string name = effect_info(best->effects.back()).name;
    const double dbic = sel.current.channel_bic - best->channel_bic;
    const double gain = 1.0 - best->cost / sel.current.cost;
    if (dbic < o.bic_threshold) {
      sel.stop = {"bic", name, name + " lowers the channel BIC by " + fmt(dbic) + ", less than " + fmt(o.bic_threshold)};
      return;
    }
    if (gain < o.min_gain) {
      sel.stop = {"gain", name, name + " cuts the cost by " + fmt(100.0 * gain) + " %, less than " + fmt(100.0 * o.min_gain) + " %"};
      return;
    }
    // The price of an added effect: no channel the accepted ones fit to the noise made worse by a factor.
    if (round > 0) {
      for (std::size_t c = 0; c < best->channel_cost.size() && c < sel.current.channel_cost.size(); ++c)
        if (sel.current.channel_cost[c] <= o.misfit_channel_cost &&
            best->channel_cost[c] > o.max_channel_worsening * sel.current.channel_cost[c]) {
          const std::string ch = channel_names()[kCompared[pr.prep->compared[c]]];
          sel.stop = {"price", name,
                      name + " beside the accepted effects raises " + ch + " from " + fmt(sel.current.channel_cost[c]) +
                          " to " + fmt(best->channel_cost[c]) + ", more than " + fmt(o.max_channel_worsening) +
                          " times"};
          return;
        }
    }
    // A delay shorter than half the record's sample interval shifts no sample: the record cannot tell it from its
    // inputs' interpolation between samples (at 10 Hz, nominal independent records got delays of 0.016-0.034 s at
    // many sigmas: 96495702, docs/validation.md eighth part).
    if (best->effects.back() == Effect::kTimeDelay) {
      double longest = 0.0;
      for (int j : effect_info(Effect::kTimeDelay).params)
        longest = std::max(longest, std::abs(best->ext[j] - sel.current.ext[j]));
      const double resolved = kResolvedSampleFraction * pr.prep->record_dt_s;
      if (longest < resolved) {
        sel.stop = {"resolution", name,
                    name + "'s longest delay, " + fmt(longest) + " s, is shorter than half the record's sample " +
                        "interval (" + fmt(resolved) + " s): the record cannot tell it from its inputs' interpolation"};
        return;
      }
    }
    // The BIC counts every residual as independent; they are not (a structural misfit is coloured over seconds).
    // The robust Wald test on the long-run-variance covariance asks whether the effect's values differ from the
    // base's by more than min_wald_sigma of that uncertainty (the sensor side's 5 sigma), on the relaxation's
    // estimate (relaxed_fit: each misfit channel weighed by its own misfit; the pooled fit stays the selection's).
    int dof = 0;
    const Fit relaxed = relaxed_fit(pr, *best);
    sel.replays += relaxed.replays;
    const double wald = wald_statistic(relaxed, sel.current.ext, &dof);
    const double needed = chi2_quantile_sigma(dof, o.min_wald_sigma);
    if (wald < needed) {
      sel.stop = {"wald", name,
                  name + "'s values differ from the base's by a robust Wald statistic of " +
                      (wald < 0.0 ? std::string("none (no covariance)") : fmt(wald)) + ", less than the " +
                      fmt(needed) + " of " + fmt(o.min_wald_sigma) + " sigma"};
      return;
    }
    sel.steps.push_back({*best, sel.current.cost, best->effects.back(), dbic});
    sel.selected.push_back(best->effects.back());
    sel.current = *best;
    // Combinations are searched only when the effects so far leave more than noise.
    if (sel.current.cost <= o.combination_cost) {
      sel.stop = {"noise", "", "the cost left, " + fmt(sel.current.cost) + ", is within " + fmt(o.combination_cost)};
      return;
    }
  }
  sel.stop = {"max_effects", "", std::to_string(o.max_effects) + " effects, the most combined"};
}

/// Each accepted effect replaced by each of the best `combination_candidates` other single-fit candidates (from the
/// candidate's single-fit values, the others' current ones), and, in a set of two or more, left out (the others from
/// their single fits); each set refitted.
std::vector<Rival> rival_fits(const Problem& pr, const ExtensionValues& ext, const Selection& sel,
                              const ValidationOptions& o) {
  const std::vector<Fit> ranked = ranked_by_bic(sel.singles);
  std::vector<Rival> rivals;
  std::vector<std::vector<Effect>> sets;
  std::vector<ExtensionValues> starts;
  for (std::size_t i = 0; i < sel.selected.size(); ++i) {
    int tried = 0;
    for (const Fit& c : ranked) {
      const Effect e = c.effects.back();
      if (std::find(sel.selected.begin(), sel.selected.end(), e) != sel.selected.end()) continue;
      if (tried++ >= o.combination_candidates) break;
      std::vector<Effect> set = sel.selected;
      set[i] = e;
      ExtensionValues start = sel.current.ext;
      for (int j : effect_info(sel.selected[i]).params) start[j] = ext[j];
      for (int j : effect_info(e).params) start[j] = c.ext[j];
      rivals.push_back({sel.selected[i], e, false, Fit{}});
      sets.push_back(set);
      starts.push_back(start);
    }
    if (sel.selected.size() > 1) {
      std::vector<Effect> set = sel.selected;
      set.erase(set.begin() + static_cast<std::ptrdiff_t>(i));
      // The others from their single fits: their values in the set are those the removed effect distorted.
      ExtensionValues start = sel.current.ext;
      for (int j : effect_info(sel.selected[i]).params) start[j] = ext[j];
      for (Effect e : set)
        for (const Fit& c : sel.singles)
          if (c.effects.back() == e)
            for (int j : effect_info(e).params) start[j] = c.ext[j];
      rivals.push_back({sel.selected[i], sel.selected[i], true, Fit{}});
      sets.push_back(set);
      starts.push_back(start);
    }
  }
  parallel_for(o.threads, sets.size(), [&](std::size_t i) { rivals[i].fit = fit_effects(pr, sets[i], starts[i], false); });
  return rivals;
}

/// Swap step: a greedy pick can take an effect that mimics the true one (an actuator lag for the delays), and the
/// pair it then builds leaves more than noise. Each accepted effect is replaced by each of the best other single-fit
/// candidates and the set refitted (rival_fits); the set of lowest channel_bic is kept, its steps in the order of
/// their single fits. The pooled BIC of forward selection would keep a lag that fits p and q to 3-4 times their noise
/// to shave the yaw channel's structural misfit (docs/validation.md, "the lag for a delay"); the channel BIC weighs
/// that misfit by its relative change. The rivals of the set kept stay in `sel.rivals` for contested().
void swap_step(const Problem& pr, const ExtensionValues& ext, double baseline, const ValidationOptions& o,
               Selection& sel) {
  if (sel.selected.empty() || sel.current.cost <= o.combination_cost) return;
  sel.rivals = rival_fits(pr, ext, sel, o);
  const Fit* best = nullptr;
  double best_bic = sel.current.channel_bic;
  for (const Rival& r : sel.rivals) {
    sel.replays += r.fit.replays;
    if (!r.removed && r.fit.channel_bic < best_bic) best_bic = r.fit.channel_bic, best = &r.fit;
  }
  if (!best) return;
  std::vector<Effect> order = best->effects;
  auto single_bic = [&](Effect e) {
    for (const Fit& s1 : sel.singles)
      if (s1.effects.back() == e) return s1.channel_bic;
    return sel.baseline_channel_bic;
  };
  std::sort(order.begin(), order.end(), [&](Effect a, Effect b) { return single_bic(a) < single_bic(b); });
  sel.steps.clear();
  double before_cost = baseline, before_bic = sel.baseline_channel_bic;
  for (std::size_t i = 0; i < order.size(); ++i) {
    Fit stage = *best;
    if (i + 1 < order.size())
      for (const Fit& s1 : sel.singles)
        if (s1.effects.back() == order[i]) stage = s1;
    sel.steps.push_back({stage, before_cost, order[i], before_bic - stage.channel_bic});
    before_cost = stage.cost;
    before_bic = stage.channel_bic;
  }
  sel.selected = order;
  sel.current = *best;
  sel.rivals = rival_fits(pr, ext, sel, o);
  for (const Rival& r : sel.rivals) sel.replays += r.fit.replays;
}

/// A finding is contested when one of its rivals (the final set with it replaced by another candidate, refitted)
/// fits a channel to the noise that the final model leaves misfit: that channel's cost is above misfit_channel_cost
/// in the final model, at most misfit_channel_cost with the rival, and at least `contest_ratio` times the rival's.
/// So is a finding of a set of two or more when the set without it, refitted, fits such a channel to the noise: the
/// finding buys its gain elsewhere by spoiling that channel (record 71829308: a lag of 0.064 s beside delays of
/// 0.02-0.04 s, for delays of 0.05-0.10 s, takes p from 1.53 to 2.40).
/// The two explanations then each fit some channel better than the other: the finding is tentative, and the rival
/// listed with the channel. The final set's pooled or channel BIC may still prefer it (record 5314406 of the
/// independent batch: a lag of 0.098 s for delays of 0.04-0.09 s fits u, theta and the structurally misfit r better,
/// and leaves p at 4.1 where the delays fit it to 1.5).
void contested(const Prepared& prep, const Selection& sel, const std::vector<double>& final_cost,
               const ValidationOptions& o, std::vector<Finding>& findings) {
  const Fit& fin = sel.current;
  const auto& t = extension_param_table();
  for (Finding& f : findings) {
    if (effect_info(f.effect).sensor_side) continue;
    for (const Rival& r : sel.rivals) {
      if (r.replaced != f.effect || r.fit.channel_cost.size() != final_cost.size()) continue;
      int worst = -1;
      double ratio = 0.0;
      for (std::size_t c = 0; c < final_cost.size(); ++c) {
        const double a = final_cost[c], b = r.fit.channel_cost[c];
        // Without the finding no ratio is asked: the finding itself spoils a channel the others fit to the noise.
        if (a > o.misfit_channel_cost && b <= o.misfit_channel_cost && (r.removed || a >= o.contest_ratio * b) &&
            a / b > ratio)
          ratio = a / b, worst = static_cast<int>(c);
      }
      if (worst < 0) continue;
      Contest k;
      k.effect = r.removed ? "none" : effect_info(r.by).name;
      k.channel = channel_names()[kCompared[prep.compared[worst]]];
      k.channel_cost = final_cost[worst];
      k.rival_channel_cost = r.fit.channel_cost[worst];
      k.rival_cost = r.fit.cost;
      if (!r.removed)
        for (int j : effect_info(r.by).params) k.parameters.push_back({t[j].key, excited(prep, j) ? r.fit.ext[j] : kNaN});
      f.evidence += "; contested" + (r.removed ? ": without " + f.name : " by " + k.effect + ": with it in place of " + f.name) +
                    " the model fits " + k.channel +
                    " to " + fmt(k.rival_channel_cost) + " (noise 1), where the final model leaves " +
                    fmt(k.channel_cost) + " (total cost " + fmt(r.fit.cost) + " against " + fmt(fin.cost) + ")";
      f.contested_by.push_back(std::move(k));
    }
  }
}

/// Why the record cannot determine parameter `j` of the final fit (empty when it can): its channel never moves, it
/// ends at a bound, or its Fisher information is too small.
std::string identifiability(const Prepared& prep, const Fit& fit, int j, const ValidationOptions& o) {
  const auto& info = extension_param_table()[j];
  if (!excited(prep, j))
    return std::string("its input channel ") + control_names()[info.channel] + " never moves (RMS " +
           fmt(prep.input_rms[info.channel], 2) + " rad over its most active segment after the steady start, below " +
           fmt(kMinInputRms) + " rad)";
  int q = -1;
  for (std::size_t i = 0; i < fit.params.size(); ++i)
    if (fit.params[i] == j) q = static_cast<int>(i);
  if (q < 0) return {};
  const double range = info.upper - info.lower, v = fit.ext[j];
  if (v - info.lower <= 1e-3 * range || info.upper - v <= 1e-3 * range)
    return "the fit ends at a bound of its range [" + fmt(info.lower) + ", " + fmt(info.upper) + "]";
  const double sg = fit.sigma[q];
  if (!std::isfinite(sg)) return "Fisher information singular (the record's residuals do not change with it)";
  if (sg > o.max_sigma_fraction * range)
    return "Fisher information too small: one sigma " + fmt(sg) + " is more than " + fmt(100 * o.max_sigma_fraction, 2) +
           " % of its range " + fmt(range);
  return {};
}

/// The vehicle-side findings: each effect's cost as it entered, its values and uncertainty from the final joint fit.
/// A parameter the record cannot determine is NaN (null), listed in the finding's not_identifiable, and its value in
/// the extended model goes back to the base's.
void vehicle_findings(Selection& sel, const Prepared& prep, const ExtensionValues& nominal, const ValidationOptions& o,
                      std::vector<Finding>& findings) {
  const auto& t = extension_param_table();
  const Fit final_fit = sel.current;
  for (const Step& st : sel.steps) {
    Finding f;
    f.effect = st.added;
    f.name = effect_info(st.added).name;
    f.cost_before = st.cost_before;
    f.cost_after = st.fit.cost;
    f.gain = 1.0 - st.fit.cost / st.cost_before;
    f.delta_bic = st.dbic;
    for (int j : effect_info(st.added).params) {
      const std::string why = identifiability(prep, final_fit, j, o);
      if (!why.empty()) {
        f.not_identifiable.push_back({t[j].key, why});
        f.parameters.push_back({t[j].key, kNaN});
        f.uncertainty.push_back({t[j].key, kNaN});
        f.uncertainty_independent_segments.push_back({t[j].key, kNaN});
        f.history_information_share.push_back({t[j].key, kNaN});
        sel.current.ext[j] = nominal[j];
        continue;
      }
      f.parameters.push_back({t[j].key, final_fit.ext[j]});
      double sg = kNaN, si = kNaN, hs = kNaN;
      for (std::size_t q = 0; q < final_fit.params.size(); ++q)
        if (final_fit.params[q] == j)
          sg = final_fit.sigma[q], si = final_fit.sigma_independent[q], hs = final_fit.history_share[q];
      f.uncertainty.push_back({t[j].key, sg});
      f.uncertainty_independent_segments.push_back({t[j].key, si});
      f.history_information_share.push_back({t[j].key, hs});
    }
    findings.push_back(f);
  }
}

/// The index of an extension parameter's key in extension_param_table(), -1 when there is none.
int param_index(const std::string& key) {
  const auto& t = extension_param_table();
  for (int j = 0; j < kExtensionParamCount; ++j)
    if (key == t[j].key) return j;
  return -1;
}

/// The calibrated uncertainty of every finding: the sandwich sigma with the systematic floor of the misfit the final
/// model leaves (ValidationOptions::floor_range_fraction) and, for a record coarser than the grid, the input scales'
/// and delays' floors of its interpolated inputs (interpolation_scale_floor, interpolation_delay_floor); a gyro bias
/// and scale factor with their constant floors (bias_floor_rad_s, scale_floor).
void calibrate(const ValidationOptions& o, const Prepared& prep, double final_cost, std::vector<Finding>& findings) {
  const auto& t = extension_param_table();
  const double excess = std::max(final_cost - 1.0, 0.0);
  // A record coarser than the grid: the interpolated inputs' error in the regressor (ValidationOptions).
  const bool coarse = prep.record_dt_s > prep.dt + 1e-9;
  for (Finding& f : findings) {
    f.uncertainty_calibrated.clear();
    f.systematic_floor.clear();
    // `parameters`, `uncertainty` and `history_information_share` list the effect's parameters in one order.
    for (std::size_t i = 0; i < f.uncertainty.size(); ++i) {
      const NamedValue& u = f.uncertainty[i];
      const int q = param_index(u.key);
      double fl = 0.0;
      if (f.effect == Effect::kSensorBias)
        fl = o.bias_floor_rad_s;
      else if (f.effect == Effect::kSensorScale)
        fl = o.scale_floor;
      else if (!effect_info(f.effect).sensor_side && q >= 0)
        fl = o.floor_range_fraction * (t[q].upper - t[q].lower) * std::sqrt(excess);
      if (coarse && std::isfinite(u.value) && q >= 0 && t[q].channel >= 0 &&
          (f.effect == Effect::kInputScale || f.effect == Effect::kTimeDelay)) {
        const double share = prep.input_interpolation_share[t[q].channel];
        if (f.effect == Effect::kTimeDelay) {
          fl = std::hypot(fl, o.interpolation_delay_floor * prep.record_dt_s * std::sqrt(share));
        } else {
          // The trim residuals take the recorded trim, not the interpolated histories: only the histories' part of
          // the estimate carries their bias.
          const bool same = i < f.parameters.size() && f.parameters[i].key == u.key;
          const double value = same ? f.parameters[i].value : 0.0;
          const double h = i < f.history_information_share.size() && f.history_information_share[i].key == u.key
                               ? f.history_information_share[i].value
                               : kNaN;
          const double history = std::isfinite(h) ? h : 1.0;
          fl = std::hypot(fl, o.interpolation_scale_floor * share * history * std::abs(value));
        }
      }
      f.systematic_floor.push_back({u.key, std::isfinite(u.value) ? fl : kNaN});
      f.uncertainty_calibrated.push_back({u.key, std::hypot(u.value, fl)});
    }
  }
}

/// Per-channel costs and Theil coefficients, and the traces, before and after; the trim offsets.
void channel_results(const Prepared& prep, const std::vector<double>& res_before, const ReplayOutput& before,
                     const std::vector<double>& res_after, const ReplayOutput& after, ValidationResult& result) {
  result.grid_time_s = prep.t;
  for (std::size_t c = 0; c < prep.compared.size(); ++c) {
    const int j = prep.compared[c];
    ChannelCost cc;
    cc.channel = channel_names()[kCompared[j]];
    cc.theil_before = theil(prep.dy[j], before.y[j]);
    cc.theil_after = after.trimmed ? theil(prep.dy[j], after.y[j]) : kNaN;
    double sb = 0, sa = 0;
    for (int k = 0; k < prep.n; ++k) {
      sb += res_before[c * prep.n + k] * res_before[c * prep.n + k];
      sa += res_after[c * prep.n + k] * res_after[c * prep.n + k];
    }
    cc.cost_before = sb / prep.n;
    cc.cost_after = sa / prep.n;
    cc.noise_sigma = prep.sigma[j];
    cc.noise_ratio = prep.noise_ratio[j];
    cc.noise_resolved = prep.noise_resolved[j];
    if (!cc.noise_resolved) result.unresolved_noise_channels.push_back(cc.channel);
    result.channels.push_back(cc);
    result.traces.push_back({cc.channel, prep.dy[j], before.y[j], after.trimmed ? after.y[j] : before.y[j]});
  }
  const char* trim_names[] = {"coll_mr_rad", "b1_rad", "a1_rad", "coll_tr_rad", "theta_rad", "phi_rad"};
  auto trim_offsets = [&](const TrimResult& tr) {
    std::vector<NamedValue> v;
    for (int i = 0; i < kControlCount; ++i) v.push_back({trim_names[i], prep.u0[i] - tr.controls[i]});
    v.push_back({trim_names[4], prep.y0[7] - tr.state[sx::theta]});
    v.push_back({trim_names[5], prep.y0[6] - tr.state[sx::phi]});
    return v;
  };
  result.trim_offset_before = trim_offsets(before.trim.trim);
  if (after.trimmed) result.trim_offset_after = trim_offsets(after.trim.trim);
}

/// Step 5: the frequency domain per axis, measured (Welch) beside the plant linearized before and after.
void frequency_domain(const Prepared& prep, const VehicleConfig& base, const ExtensionValues& ext_before,
                      const ReplayOutput& before, const ExtensionValues& ext_after, const ReplayOutput& after,
                      ValidationResult& result) {
  struct AxisDef { int control; int channel; int state; };
  const AxisDef axes[] = {{cx::a1, 3, sx::p}, {cx::b1, 4, sx::q}, {cx::coll_tr, 5, sx::r}, {cx::coll_mr, 2, sx::w}};
  const plant::PlantModel m_before = plant::build_plant(apply_extension(base, ext_before), 0.5 * prep.dt);
  const plant::PlantModel m_after = plant::build_plant(apply_extension(base, ext_after), 0.5 * prep.dt);
  for (const AxisDef& a : axes) {
    if (prep.dy[a.channel].empty()) continue;
    const Spectra sp = welch(prep.du[a.control], prep.dy[a.channel], prep.steady, prep.dt, 0.1,
                             std::min(5.0, 0.25 / prep.dt));
    if (sp.freq_hz.empty()) continue;
    AxisResponse ar;
    ar.input = control_names()[a.control];
    ar.output = channel_names()[kCompared[a.channel]];
    ar.freq_hz = sp.freq_hz;
    ar.coherence = sp.coherence;
    const auto hb = model_response(m_before, before.trim, a.control, a.state, sp.freq_hz);
    const auto ha = after.trimmed ? model_response(m_after, after.trim, a.control, a.state, sp.freq_hz) : hb;
    double ref = 0, refb = 0, refa = 0;
    for (std::size_t i = 0; i < sp.freq_hz.size(); ++i) {
      ar.gain_db.push_back(20 * std::log10(std::abs(sp.h[i])));
      ref = unwrap_deg(std::arg(sp.h[i]) * 180 / kPi, ref);
      ar.phase_deg.push_back(ref);
      if (i < hb.size()) {
        ar.model_gain_db.push_back(20 * std::log10(std::abs(hb[i])));
        refb = unwrap_deg(std::arg(hb[i]) * 180 / kPi, refb);
        ar.model_phase_deg.push_back(refb);
      }
      if (i < ha.size()) {
        ar.final_gain_db.push_back(20 * std::log10(std::abs(ha[i])));
        refa = unwrap_deg(std::arg(ha[i]) * 180 / kPi, refa);
        ar.final_phase_deg.push_back(refa);
      }
    }
    ar.cifer_before = cifer_cost(sp, hb, &ar.coherent_bins);
    ar.cifer_after = cifer_cost(sp, ha, nullptr);
    if (a.state != sx::w)
      ar.fod_valid = fit_first_order_delay(sp.freq_hz, sp.h, sp.coherence, ar.fod_a_1_s, ar.fod_b, ar.fod_delay_s) &&
                     fit_first_order_delay(sp.freq_hz, hb, sp.coherence, ar.fod_model_a_1_s, ar.fod_model_b,
                                           ar.fod_model_delay_s);
    result.axes.push_back(ar);
  }
}

/// The evidence in words for the vehicle-side findings.
void write_evidence(const ValidationResult& result, std::vector<Finding>& findings) {
  for (Finding& f : findings) {
    if (effect_info(f.effect).sensor_side) continue;
    std::ostringstream ev;
    ev << "cost " << fmt(f.cost_before) << " -> " << fmt(f.cost_after) << " (" << fmt(100 * f.gain, 3)
       << " % lower, BIC lower by " << fmt(f.delta_bic, 4) << ")";
    // Channels that improved most.
    std::vector<const ChannelCost*> ch;
    for (const auto& c : result.channels) ch.push_back(&c);
    std::sort(ch.begin(), ch.end(), [](const ChannelCost* a, const ChannelCost* b) {
      return a->cost_before - a->cost_after > b->cost_before - b->cost_after;
    });
    ev << "; largest improvement in";
    for (std::size_t i = 0; i < std::min<std::size_t>(2, ch.size()); ++i)
      ev << " " << ch[i]->channel << " (Theil " << fmt(ch[i]->theil_before, 2) << " -> " << fmt(ch[i]->theil_after, 2) << ")";
    if (f.effect == Effect::kPayload || f.effect == Effect::kGroundEffect || f.effect == Effect::kWind) {
      ev << "; trim offset recorded - model before:";
      for (const auto& t : result.trim_offset_before) ev << " " << t.key << " " << fmt(t.value, 2);
    }
    if (f.effect == Effect::kTimeDelay || f.effect == Effect::kActuatorLag) {
      for (const auto& a : result.axes)
        if (a.fod_valid)
          ev << "; " << a.output << "/" << a.input << " phase falls linearly with frequency: first-order+delay fit "
             << "T_d = " << fmt(a.fod_delay_s, 2) << " s measured vs " << fmt(a.fod_model_delay_s, 2) << " s model";
    }
    if (f.effect == Effect::kYawDamper) {
      for (const auto& a : result.axes)
        if (a.output == "r" && a.fod_valid)
          ev << "; yaw-rate pole a = " << fmt(a.fod_a_1_s, 2) << " 1/s measured vs " << fmt(a.fod_model_a_1_s, 2)
             << " 1/s model (more damping)";
    }
    f.evidence = ev.str();
  }
}

/// The common-scale test (ValidationOptions::common_scale_cost_margin): for an input_scale finding whose scales all
/// lie on one side of the base's (some beyond 2 calibrated sigma of it, none so on the other side), the control power
/// a rotor speed off nominal scales, rotor_speed's single-fit cost over input_scale's when it is at most 1 + margin;
/// 0 when the test does not apply.
double common_scale_ratio(const Finding& f, const ExtensionValues& nominal, double scale_cost, double rotor_cost,
                          double margin) {
  if (f.effect != Effect::kInputScale) return 0.0;
  int up = 0, down = 0;
  for (std::size_t i = 0; i < f.parameters.size() && i < f.uncertainty_calibrated.size(); ++i) {
    const double v = f.parameters[i].value, sg = f.uncertainty_calibrated[i].value;
    const int j = param_index(f.parameters[i].key);
    if (!std::isfinite(v) || j < 0) continue;
    const double beyond = std::isfinite(sg) ? 2.0 * sg : 0.0;
    up += v - nominal[j] > beyond;  // the base's scale (1 unless its configuration sets a throw)
    down += nominal[j] - v > beyond;
  }
  if ((up > 0) == (down > 0)) return 0.0;  // both ways, or none beyond its interval
  const double ratio = rotor_cost / scale_cost;
  return std::isfinite(ratio) && ratio <= 1.0 + margin ? ratio : 0.0;
}

/// How far two fitted models lie apart under a doublet on `channel` (amplitude as the synthetic records', at 1 s,
/// 0.5 s each way, 5 s flown from each model's own trim): the RMS over time and the `counted` compared channels of
/// the difference of their responses, in units of the record's noise per channel; `uncounted_share` the share of
/// model a's response (its squares in noise units) that lies in the channels not counted.
double doublet_separation(const Prepared& prep, const VehicleConfig& base, const ExtensionValues& a,
                          const ExtensionValues& b, int channel, const std::vector<bool>& counted,
                          InputSignal& doublet, double& uncounted_share) {
  uncounted_share = 0.0;
  constexpr double kAmplitude[] = {0.015, 0.012, 0.012, 0.02};
  doublet.kind = InputSignal::Kind::kDoublet;
  doublet.channel = channel;
  doublet.amplitude_rad = kAmplitude[channel];
  doublet.start_s = 1.0;
  doublet.width_s = 0.5;
  const int steps = static_cast<int>(std::round(5.0 / prep.dt));
  std::array<std::vector<double>, 9> ya, yb;
  auto fly = [&](const ExtensionValues& ext, std::array<std::vector<double>, 9>& y) {
    const plant::PlantModel m = plant::build_plant(apply_extension(base, ext), 0.5 * prep.dt);
    const plant::PlantTrim pt = trim_at_start(prep, m);
    if (!pt.trim.converged) return false;
    plant::PlantState st;
    plant::reset(m, st, pt.trim.state, pt.trim.controls, 0, 0.0);
    const Eigen::Vector3d gyro0 = st.gyro_rad_s;
    for (int j : prep.compared) y[j].assign(steps, 0.0);
    for (int k = 0; k < steps; ++k) {
      for (int j : prep.compared)
        y[j][k] = (j >= 3 && j <= 5) ? st.gyro_rad_s[j - 3] - gyro0[j - 3]
                                     : st.x[kComparedState[j]] - pt.trim.state[kComparedState[j]];
      for (int half = 0; half < 2; ++half) {
        ControlVector cmd = pt.trim.controls;
        cmd[channel] += doublet.value(st.time_s);
        plant::step(m, st, cmd);
      }
    }
    return true;
  };
  if (!fly(a, ya) || !fly(b, yb)) return 0.0;
  double sq = 0, response = 0, response_uncounted = 0;
  int count = 0;
  for (std::size_t c = 0; c < prep.compared.size(); ++c) {
    const int j = prep.compared[c];
    for (int k = 0; k < steps; ++k) {
      const double r = std::pow(ya[j][k] / prep.sigma[j], 2);
      response += r;
      if (!counted[c]) response_uncounted += r;
    }
    if (!counted[c]) continue;
    for (int k = 0; k < steps; ++k, ++count) sq += std::pow((ya[j][k] - yb[j][k]) / prep.sigma[j], 2);
  }
  uncounted_share = response > 0 ? response_uncounted / response : 0.0;
  return count ? std::sqrt(sq / count) : 0.0;
}

/// The alternatives of the first vehicle-side finding: every other single-effect fit whose BIC is within
/// `alternative_bic` of the finding's own single fit, with the doublet that separates the two best.
/// Per compared channel the residual's integrated autocorrelation time in grid steps, tau = 1 + 2 sum_l (1 - l/(L+1))
/// rho_l over lags l = 1 .. L = one segment (Bartlett's weights; at least 1): 1 for white noise, the structural
/// misfit's many steps. n / tau is the channel's effective number of independent residuals.
std::vector<double> correlation_times(const Prepared& p, const std::vector<double>& res) {
  const int nc = static_cast<int>(p.compared.size()), lags = std::min(p.segment, p.n - 1);
  std::vector<double> tau(nc, 1.0);
  for (int c = 0; c < nc; ++c) {
    const double* r = res.data() + static_cast<std::size_t>(c) * p.n;
    double mean = 0;
    for (int k = 0; k < p.n; ++k) mean += r[k] / p.n;
    double var = 0;
    for (int k = 0; k < p.n; ++k) var += (r[k] - mean) * (r[k] - mean);
    if (!(var > 0)) continue;
    double sum = 0;
    for (int l = 1; l <= lags; ++l) {
      double acf = 0;
      for (int k = l; k < p.n; ++k) acf += (r[k] - mean) * (r[k - l] - mean);
      sum += (1.0 - static_cast<double>(l) / (lags + 1)) * acf / var;
    }
    tau[c] = std::clamp(1.0 + 2.0 * sum, 1.0, static_cast<double>(p.n));
  }
  return tau;
}

void alternatives(const Problem& pr, const Prepared& prep, const Selection& sel, const ValidationOptions& o,
                  const ExtensionValues& nominal, const std::vector<double>& tau,
                  const std::vector<double>& final_channel_cost, std::vector<Finding>& findings) {
  if (sel.steps.empty()) return;
  const Effect first = sel.steps.front().added;
  const Fit* own = nullptr;
  for (const Fit& f : sel.singles)
    if (f.effects.back() == first) own = &f;
  Finding* finding = nullptr;
  for (Finding& f : findings)
    if (f.effect == first && !effect_info(f.effect).sensor_side) finding = &f;
  if (!own || !finding) return;
  const double own_bic = own->channel_bic;
  const auto& t = extension_param_table();
  // The test is read in the channels the final model fits. Where it leaves a misfit (the structural mismatch of a
  // record from another model), the two fitted models differ by how each bends to that misfit, and a test flight
  // shows the misfit, not which of the two is right (record 6100: a pedal doublet 2.1 sigmas apart, all of it in r,
  // whose misfit the rotor speed's r50 tail rotor carries). So is a channel whose noise the record does not resolve:
  // its cost is a lower bound, and a misfit there is not excluded (10 Hz record 6300: r's cost 1.41, unresolved; the
  // pedal doublet offered there picked input_scale for a rotor speed). Every channel when none is left.
  std::vector<bool> counted(prep.compared.size(), true);
  std::string counted_names;
  for (std::size_t c = 0; c < counted.size() && c < final_channel_cost.size(); ++c)
    counted[c] = final_channel_cost[c] <= o.misfit_channel_cost && prep.noise_resolved[prep.compared[c]];
  const bool fits_none = std::none_of(counted.begin(), counted.end(), [](bool b) { return b; });
  if (fits_none) counted.assign(counted.size(), true);
  for (std::size_t c = 0; c < counted.size(); ++c)
    if (!counted[c]) counted_names += (counted_names.empty() ? "" : " ") +
                                      std::string(channel_names()[kCompared[prep.compared[c]]]);
  const std::string read_in = fits_none ? "; the final model fits no channel, so it is read in all of them"
                              : counted_names.empty() ? ""
                                                      : " outside " + counted_names + ", misfit or unresolved";
  // The alternative `f` with the doublet that separates it from the finding, named in the finding's evidence.
  auto add = [&](const Fit& f, double d, double d_effective, const std::string& why) {
    const Effect e = f.effects.back();
    Alternative alt;
    alt.effect = effect_info(e).name;
    alt.cost = f.cost;
    alt.delta_bic = d;
    alt.delta_bic_effective = d_effective;
    alt.reason = why;
    for (int j : effect_info(e).params) alt.parameters.push_back({t[j].key, excited(prep, j) ? f.ext[j] : kNaN});
    std::array<double, kControlCount> sep{}, uncounted{};
    std::array<InputSignal, kControlCount> doublets;
    parallel_for(o.threads, kControlCount, [&](std::size_t c) {
      sep[c] = doublet_separation(prep, *pr.base, own->ext, f.ext, static_cast<int>(c), counted, doublets[c],
                                  uncounted[c]);
    });
    // A doublet whose response lies mostly in the misfit channels is read there by whoever flies it: the pedal's in
    // r, where on 6100 and 6107 both fitted models and the truth's rotor speed leave r's cost at 12-16 in the test
    // flight, so the test shows r's misfit. Such an input is offered only when every input's response is so.
    int best = -1;
    for (int c = 0; c < kControlCount; ++c)
      if (uncounted[c] <= 0.5 && (best < 0 || sep[c] > sep[best])) best = c;
    if (best < 0) best = static_cast<int>(std::max_element(sep.begin(), sep.end()) - sep.begin());
    const InputSignal& d0 = doublets[best];
    alt.separation = sep[best];
    alt.separating_input = std::string("doublet:") + control_names()[best] + ":" + fmt(d0.amplitude_rad) + ":" +
                           fmt(d0.start_s) + ":" + fmt(d0.width_s);
    const std::string fits = why == "bic" ? "fits almost as well (cost " + fmt(alt.cost) + ", BIC higher by " +
                                                fmt(d, 3) + ", by " + fmt(d_effective, 3) +
                                                " over the residuals' effective numbers)"
                                          : "fits the record to " + fmt(alt.cost / own->cost, 3) +
                                                " of its cost with the one-sided scales' common control power (BIC " +
                                                "higher by " + fmt(d, 3) + ", most of it in the trim residuals)";
    finding->evidence += "; alternative " + alt.effect + " " + fits + ": a doublet on " + control_names()[best] +
                         " separates " + finding->name + " from " + alt.effect + " (responses " +
                         fmt(alt.separation, 3) + " noise sigmas apart" + read_in + ")";
    finding->alternatives.push_back(alt);
  };
  bool rotor_listed = false;
  for (const Fit& f : ranked_by_bic(sel.singles)) {
    const Effect e = f.effects.back();
    if (std::find(sel.selected.begin(), sel.selected.end(), e) != sel.selected.end()) continue;
    const double d = f.channel_bic - own_bic;
    // The same difference with each channel's n log J counted over its effective residuals, n / tau: a structural
    // misfit's coloured residual is not n independent pieces of evidence for one explanation over another.
    double d_effective = d;
    if (f.channel_cost.size() == tau.size() && own->channel_cost.size() == tau.size())
      for (std::size_t c = 0; c < tau.size(); ++c)
        d_effective -= prep.n * (1.0 - 1.0 / tau[c]) *
                       std::log(std::max(f.channel_cost[c], 1e-300) / std::max(own->channel_cost[c], 1e-300));
    if (d >= o.alternative_bic && d_effective >= o.alternative_bic) continue;
    rotor_listed = rotor_listed || e == Effect::kRotorSpeed;
    add(f, d, d_effective, "bic");
  }
  // The common-scale rule's rival (decide): an input_scale finding whose scales move together is tentative beside a
  // rotor speed that fits almost as well, its BIC higher mostly by the trim residuals. It needs a test flight as much
  // as an alternative within the BIC margin does.
  const Fit* rotor = nullptr;
  for (const Fit& f : sel.singles)
    if (f.effects.back() == Effect::kRotorSpeed) rotor = &f;
  if (rotor && !rotor_listed &&
      std::find(sel.selected.begin(), sel.selected.end(), Effect::kRotorSpeed) == sel.selected.end() &&
      common_scale_ratio(*finding, nominal, own->cost, rotor->cost, o.common_scale_cost_margin) > 0.0)
    add(*rotor, rotor->channel_bic - own_bic, kNaN, "common_scale");
}

/// Welch's averaged periodogram of one channel's residual (Hann window, `len` points, half overlap), bins 0..len/2-1.
std::vector<double> welch_psd(const double* e, int n, int len) {
  std::vector<double> psd(len / 2, 0.0);
  for (int start = 0; start + len <= n; start += len / 2) {
    double mean = 0;
    for (int i = 0; i < len; ++i) mean += e[start + i] / len;
    for (int b = 1; b < len / 2; ++b) {
      std::complex<double> x = 0;
      for (int i = 0; i < len; ++i)
        x += (0.5 - 0.5 * std::cos(kTwoPi * i / len)) * (e[start + i] - mean) * std::polar(1.0, -kTwoPi * b * i / len);
      psd[b] += std::norm(x);
    }
  }
  return psd;
}

/// Above this ratio of its Welch spectrum's peak to its median (below the record's Nyquist frequency), the residual
/// of a channel whose noise is not resolved is a coherent oscillation, not noise: on the independent 10 Hz nominal
/// records 6100-6109 p and q peak at 2-4 times the median and r's structural misfit (broad, 0.2-0.6 Hz) at 7-39, the
/// in-house 10 Hz payload and delay records at most 39; a 3 Hz vibration pickup at 253-269 (docs/validation.md,
/// eighth part).
constexpr double kCoherentPeakRatio = 100.0;

/// Where the residuals of the final model lie: the channels whose cost is above 2, the spectral peak of the worst
/// one's residual (Welch, Hann windows of 256 grid points, 50 % overlap) and its half-power band, and the segments of
/// largest cost (above twice the median); the coherent residuals of the channels whose noise is not resolved, the
/// strongest of which then gives the band.
ResidualEvidence residual_evidence(const Prepared& prep, const std::vector<double>& res) {
  ResidualEvidence ev;
  const int n = prep.n, nc = static_cast<int>(prep.compared.size());
  std::vector<std::pair<double, int>> by_cost;
  for (int c = 0; c < nc; ++c) {
    double sq = 0;
    for (int k = 0; k < n; ++k) sq += res[c * n + k] * res[c * n + k];
    by_cost.push_back({sq / n, c});
  }
  std::sort(by_cost.rbegin(), by_cost.rend());
  for (const auto& [cost, c] : by_cost)
    if (cost > 2.0 && ev.channels.size() < 3) ev.channels.push_back(channel_names()[kCompared[prep.compared[c]]]);
  if (by_cost.empty()) return ev;
  int worst = by_cost.front().second;
  int len = 256;
  while (len > 32 && len > n / 2) len /= 2;
  const double df = 1.0 / (len * prep.dt);
  // A channel whose noise the record does not resolve has its cost measured against a level that holds signal, so a
  // residual it leaves may look like noise by its cost: its spectrum tells a coherent oscillation from noise. Bins
  // up to the record's Nyquist frequency (the grid interpolates between samples above it).
  const int nyquist_bins = std::min(len / 2, static_cast<int>(std::floor(0.5 / prep.record_dt_s / df)) + 1);
  double strongest = 0.0;
  std::vector<double> psd;  // the band's channel's spectrum: the strongest coherent one's, else the costliest's
  for (int c = 0; c < nc; ++c) {
    if (prep.noise_resolved[prep.compared[c]] || nyquist_bins < 8) continue;
    std::vector<double> ps = welch_psd(&res[c * n], n, len);
    std::vector<double> band(ps.begin() + 1, ps.begin() + nyquist_bins);
    const int at = static_cast<int>(std::max_element(band.begin(), band.end()) - band.begin()) + 1;
    std::nth_element(band.begin(), band.begin() + band.size() / 2, band.end());
    const double ratio = band[band.size() / 2] > 0.0 ? ps[at] / band[band.size() / 2] : 0.0;
    if (ratio > kCoherentPeakRatio) {
      const std::string name = channel_names()[kCompared[prep.compared[c]]];
      ev.coherent.push_back({name, at * df, ratio});
      if (std::find(ev.channels.begin(), ev.channels.end(), name) == ev.channels.end()) ev.channels.push_back(name);
      if (ratio > strongest) strongest = ratio, worst = c, psd = std::move(ps);
    }
  }
  if (strongest > 0.0) psd.resize(nyquist_bins);
  else psd = welch_psd(&res[worst * n], n, len);
  const int peak = static_cast<int>(std::max_element(psd.begin() + 1, psd.end()) - psd.begin());
  int lo = peak, hi = peak;
  while (lo > 1 && psd[lo - 1] >= 0.5 * psd[peak]) --lo;
  while (hi + 1 < static_cast<int>(psd.size()) && psd[hi + 1] >= 0.5 * psd[peak]) ++hi;
  ev.peak_hz = peak * df;
  ev.band_low_hz = (lo - 0.5) * df;
  ev.band_high_hz = (hi + 0.5) * df;
  std::vector<ResidualEvidence::Segment> segs;
  for (int s0 = 0; s0 < n; s0 += prep.segment) {
    const int s1 = std::min(n, s0 + prep.segment);
    double sq = 0;
    for (int c = 0; c < nc; ++c)
      for (int k = s0; k < s1; ++k) sq += res[c * n + k] * res[c * n + k];
    segs.push_back({prep.t[s0], prep.t[s1 - 1] + prep.dt, sq / (nc * (s1 - s0))});
  }
  std::vector<double> costs;
  for (const auto& sg : segs) costs.push_back(sg.cost);
  std::nth_element(costs.begin(), costs.begin() + costs.size() / 2, costs.end());
  const double median = costs[costs.size() / 2];
  std::sort(segs.begin(), segs.end(), [](const auto& a, const auto& b) { return a.cost > b.cost; });
  for (const auto& sg : segs)
    if (sg.cost > 2.0 * median && ev.segments.size() < 3) ev.segments.push_back(sg);
  std::ostringstream t;
  t << "residual in";
  if (ev.channels.empty()) t << " no channel above twice the noise";
  for (const auto& c : ev.channels) t << " " << c;
  for (const auto& c : ev.coherent)
    t << "; " << c.channel << "'s residual is a coherent oscillation at " << fmt(c.peak_hz) << " Hz (" << fmt(c.peak_to_median)
      << " times its spectrum's median) where the record does not resolve the noise";
  t << "; spectral peak of " << channel_names()[kCompared[prep.compared[worst]]] << " at " << fmt(ev.peak_hz) << " Hz (band "
    << fmt(ev.band_low_hz) << "-" << fmt(ev.band_high_hz) << " Hz)";
  if (!ev.segments.empty()) {
    t << "; worst segments";
    for (const auto& sg : ev.segments) t << " " << fmt(sg.start_s, 4) << "-" << fmt(sg.end_s, 4) << " s (cost " << fmt(sg.cost) << ")";
  }
  ev.text = t.str();
  return ev;
}

/// The first vehicle-side finding of `in` other than `f` with a larger ΔBIC than `f`'s (one that entered before it, or
/// would have): nullptr when `f` is the strongest.
const Finding* stronger_vehicle_finding(const Finding& f, const std::vector<Finding>& in) {
  for (const Finding& g : in)
    if (&g != &f && !effect_info(g.effect).sensor_side && g.delta_bic > f.delta_bic) return &g;
  return nullptr;
}

/// Per channel: which channels the final model still misfits, and for each vehicle-side finding what it explains
/// in each channel (the final model replayed with that effect's parameters at the base's values) and the share of it
/// that lies in misfit channels where it leaves more misfit (final cost minus the noise level 1) than it explains
/// (than later_misfit_fraction of it, for a finding beside a stronger one): there the effect may be absorbing a
/// misfit no candidate explains. And the share of what it explains that lies in the trim residuals (trim_share).
void channel_attribution(const Problem& pr, const ExtensionValues& nominal, const ExtensionValues& final_ext,
                         const std::vector<double>& after, const std::vector<double>& res_after,
                         std::vector<Finding>& findings,
                         ValidationResult& result) {
  const Prepared& prep = *pr.prep;
  const ValidationOptions& o = *pr.settings;
  std::vector<bool> misfit(after.size());
  std::vector<std::pair<double, std::string>> worst;
  for (std::size_t c = 0; c < after.size(); ++c) {
    misfit[c] = after[c] > o.misfit_channel_cost;
    if (misfit[c]) worst.push_back({after[c], channel_names()[kCompared[prep.compared[c]]]});
  }
  std::sort(worst.rbegin(), worst.rend());
  for (const auto& w : worst) result.misfit_channels.push_back(w.second);
  for (const auto& c : result.residual.coherent)
    if (std::find(result.misfit_channels.begin(), result.misfit_channels.end(), c.channel) == result.misfit_channels.end())
      result.misfit_channels.push_back(c.channel);
  std::vector<Finding*> vehicle;
  for (Finding& f : findings)
    if (!effect_info(f.effect).sensor_side) vehicle.push_back(&f);
  parallel_for(o.threads, vehicle.size(), [&](std::size_t i) {
    Finding& f = *vehicle[i];
    // A finding that entered after a stronger one fitted what that one left (in a record from another model, mostly
    // the structural misfit): it must explain more than 1 / later_misfit_fraction times the misfit it leaves.
    const double fraction = stronger_vehicle_finding(f, findings) ? o.later_misfit_fraction : 1.0;
    ExtensionValues without = final_ext;
    for (int j : effect_info(f.effect).params) without[j] = nominal[j];
    std::vector<double> res(prep.residual_count);
    replay(prep, *pr.base, without, o, res.data(), nullptr);
    const std::vector<double> cw = channel_costs(prep, res);
    double bad = 0.0, all = 0.0;
    for (std::size_t c = 0; c < after.size(); ++c) {
      const double d = cw[c] - after[c];
      f.channel_cost_reduction.push_back({channel_names()[kCompared[prep.compared[c]]], d});
      if (d <= 0.0) continue;
      all += d;
      // A channel whose noise the record does not resolve has its cost measured against a noise level that holds
      // part of the signal: its true noise level may be anywhere below the estimate, so all of the cost left there
      // may be misfit, and the test becomes cost left (rather than cost left - 1) against what the effect explains.
      const bool resolved = prep.noise_resolved[prep.compared[c]];
      if ((misfit[c] && after[c] - 1.0 > fraction * d) || (!resolved && after[c] > d)) bad += d;
    }
    f.misfit_share = all > 0.0 ? bad / all : 0.0;
    const int nc = static_cast<int>(after.size());
    double histories = 0.0, trim = 0.0;
    for (std::size_t q = 0; q < res.size(); ++q)
      (q < static_cast<std::size_t>(nc) * prep.n ? histories : trim) += res[q] * res[q] - res_after[q] * res_after[q];
    f.trim_share = trim <= 0.0 ? 0.0 : trim / (std::max(histories, 0.0) + trim);
  });
  result.replays += static_cast<int>(vehicle.size());
}

/// The verdict, per channel. A vehicle-side effect whose cost reduction lies mostly in channels the final model still
/// misfits by more than the effect explains there is tentative (it may absorb part of a misfit no candidate explains,
/// a structural mismatch); one that explains the other channels, or most of a channel's misfit, stays a finding. So
/// is one a rival contests (contested()). explained: findings, none tentative, final cost below unexplained_cost;
/// no_significant_discrepancy: nothing fitted, baseline below it; else unexplained. A detected gyro pickup (GyroPickup)
/// counts as a cost above unexplained_cost: the record is unexplained.
void decide(const ValidationOptions& o, const ExtensionValues& nominal, ValidationResult& result) {
  const double baseline = result.baseline_cost;
  // A gyro pickup is a discrepancy no candidate produces, even where the record's sampling hides it in the noise.
  const bool over = result.final_cost > o.unexplained_cost || !result.residual.coherent.empty() ||
                    result.gyro_pickup.detected;
  // Whether a finding's values differ from the base's by more than 2 calibrated sigma in at least one parameter:
  // a finding whose every estimate lies inside its own reported interval around the base has not shown a change.
  auto distinct = [&](const Finding& f) {
    for (std::size_t i = 0; i < f.parameters.size() && i < f.uncertainty_calibrated.size(); ++i) {
      const double v = f.parameters[i].value, sg = f.uncertainty_calibrated[i].value;
      const int j = param_index(f.parameters[i].key);
      if (std::isfinite(v) && j >= 0 && (!std::isfinite(sg) || std::abs(v - nominal[j]) > 2.0 * sg)) return true;
    }
    return false;
  };
  // The time histories are the evidence of a change of the vehicle. A finding whose gain lies almost all in the six
  // trim residuals rests on the model's trim, which they take as exact (r50's and Table 5.1's trims differ by up to
  // 2.3 mrad): a structural offset of the trim that no candidate is meant to absorb.
  auto rests_on_trim = [&](const Finding& f) {
    return !effect_info(f.effect).sensor_side && f.trim_share > o.max_trim_share;
  };
  // An input_scale finding whose four scales move together, the control power a rotor speed off nominal scales,
  // with rotor_speed alone fitting the record almost as well (ValidationOptions::common_scale_cost_margin): the
  // rotor speed's cost over input_scale's, or 0 when the rule does not apply.
  auto common_scale_rival = [&](const Finding& f) {
    double scale_cost = kNaN, rotor_cost = kNaN;
    for (const CandidateFit& c : result.candidates) {
      if (c.name == effect_info(Effect::kInputScale).name) scale_cost = c.cost;
      if (c.name == effect_info(Effect::kRotorSpeed).name) rotor_cost = c.cost;
    }
    return common_scale_ratio(f, nominal, scale_cost, rotor_cost, o.common_scale_cost_margin);
  };
  // An alternative within the BIC margin (the common-scale rule's rotor_speed has its own rule, and words).
  auto ambiguous_by_bic = [](const Finding& f) {
    return std::any_of(f.alternatives.begin(), f.alternatives.end(),
                       [](const Alternative& a) { return a.reason == "bic"; });
  };
  std::string lag_beside_delay;  // the pair rule's words for the message, one per finding it made tentative
  std::string common_scale;      // the common-scale rule's words for the message
  {
    std::vector<Finding> kept;
    // In a record the final model still misses (over its cost, or in a channel), an alternative that fits almost
    // as well makes the finding ambiguous: the misfit left may be what tells the two apart.
    const bool missed = over || !result.misfit_channels.empty();
    // A first-order lag and a pure delay on the actuators are one phase lag, -omega tau, at the frequencies a
    // record's manoeuvres reach: they differ by the lag's gain, 1 / sqrt(1 + (omega tau)^2), 3 % at omega tau = 0.25
    // (a 0.08 s lag at 0.5 Hz). Found together, the one that entered second (the smaller BIC gain) has taken part of
    // the first one's response, not shown its own (record 911805: a 0.069 s lag beside delays that fell from 0.04-0.08
    // s to 0.013-0.035 s).
    std::vector<const char*> beside(result.findings.size(), nullptr);
    for (std::size_t i = 0; i < result.findings.size(); ++i) {
      const Effect e = result.findings[i].effect;
      if (e != Effect::kActuatorLag && e != Effect::kTimeDelay) continue;
      const Effect other = e == Effect::kActuatorLag ? Effect::kTimeDelay : Effect::kActuatorLag;
      for (const Finding& g : result.findings)
        if (g.effect == other && g.delta_bic > result.findings[i].delta_bic) beside[i] = effect_info(other).name;
    }
    for (std::size_t i = 0; i < result.findings.size(); ++i) {
      Finding& f = result.findings[i];
      const bool shows_change = distinct(f);
      const bool on_trim = rests_on_trim(f);
      const double rotor_ratio = common_scale_rival(f);
      const bool tentative = !effect_info(f.effect).sensor_side &&
                             ((over && result.misfit_channels.empty()) || f.misfit_share > o.misfit_share ||
                              !f.contested_by.empty() || (missed && ambiguous_by_bic(f)) || !shows_change ||
                              beside[i] || on_trim || rotor_ratio > 0);
      if (rotor_ratio > 0) {
        const std::string words = "its scales move together, as a rotor speed off nominal scales every control's " +
                                  std::string("power, and rotor_speed alone fits the record to ") +
                                  fmt(rotor_ratio, 3) + " of its cost";
        f.evidence += "; " + words + ": tentative";
        common_scale += "; " + f.name + ": " + words;
      }
      if (on_trim)
        f.evidence += "; " + fmt(100.0 * f.trim_share, 3) + " % of what it explains lies in the trim residuals, " +
                      "not in the time histories: tentative";
      if (beside[i]) {
        f.evidence += std::string("; found beside ") + beside[i] + ", which entered first: a lag and a delay are one " +
                      "phase lag at the record's frequencies, so the record does not separate them: tentative";
        lag_beside_delay += "; " + f.name + " entered beside " + beside[i] +
                            ", and a lag and a delay are one phase lag at the record's frequencies";
      }
      if (tentative && !shows_change) f.evidence += "; every value lies within 2 calibrated sigma of the base's: tentative";
      (tentative ? result.tentative : kept).push_back(std::move(f));
    }
    result.findings = std::move(kept);
  }
  // A candidate that passed the BIC and gain tests but was refused says why (the user sees what was not taken).
  const SelectionStop& stop = result.selection_stop;
  const bool refusal = stop.reason == "wald" || stop.reason == "price" || stop.reason == "resolution";
  const std::string refused = refusal ? "; not taken: " + stop.detail : std::string();
  std::string misfit;
  for (const auto& c : result.misfit_channels) misfit += (misfit.empty() ? "" : " ") + c;
  std::string unresolved;
  for (const auto& c : result.unresolved_noise_channels) unresolved += (unresolved.empty() ? "" : " ") + c;
  if (result.findings.empty() && result.tentative.empty()) {
    const bool fine = baseline <= o.unexplained_cost && result.residual.coherent.empty() && !result.gyro_pickup.detected;
    result.verdict = fine ? "no_significant_discrepancy" : "unexplained";
    result.message = fine ? "the model matches the record to within the noise (cost " + fmt(baseline) + ")" +
                                (unresolved.empty() ? std::string()
                                                    : "; the record's sampling does not resolve the noise of " +
                                                          unresolved + ", where a misfit below the signal's share of " +
                                                          "the noise estimate is not excluded")
                          : "the model misses the record (cost " + fmt(baseline) +
                                ") and no candidate extension explains it; " + result.residual.text;
  } else if (!over && result.tentative.empty()) {
    result.verdict = "explained";
    result.message = "cost " + fmt(baseline) + " -> " + fmt(result.final_cost);
  } else {
    result.verdict = "unexplained";
    std::string found, names, rivals;
    for (const Finding& f : result.findings) found += (found.empty() ? "" : ", ") + f.name;
    for (const Finding& f : result.tentative) names += (names.empty() ? "" : ", ") + f.name;
    for (const Finding& f : result.tentative)
      for (const Contest& k : f.contested_by)
        rivals += "; " + (k.effect == "none" ? "the model without " + f.name : k.effect + " in place of " + f.name) +
                  " fits " + k.channel + " to " +
                  fmt(k.rival_channel_cost) + ", where the final model leaves " + fmt(k.channel_cost);
    const char* verb = result.tentative.size() > 1 ? " are" : " is";
    bool by_share = false, ambiguous = false, indistinct = false, on_trim = false, common = false;
    for (const Finding& f : result.tentative) {
      on_trim = on_trim || rests_on_trim(f);
      common = common || common_scale_rival(f) > 0;
      by_share = by_share || f.misfit_share > o.misfit_share;
      ambiguous = ambiguous || (f.contested_by.empty() && f.misfit_share <= o.misfit_share && ambiguous_by_bic(f));
      for (const Alternative& a : f.alternatives)
        if (a.reason == "bic") rivals += "; " + a.effect + " fits almost as well in place of " + f.name + " (cost " + fmt(a.cost) + ")";
      indistinct = indistinct || !distinct(f);
      // Beside a stronger finding the share counts a channel where the misfit left is above later_misfit_fraction
      // of what the effect explains: say so, since it may explain more there than it leaves.
      if (f.misfit_share > o.misfit_share && !effect_info(f.effect).sensor_side) {
        const Finding* stronger = stronger_vehicle_finding(f, result.findings);
        if (!stronger) stronger = stronger_vehicle_finding(f, result.tentative);
        if (stronger)
          rivals += "; " + f.name + " entered beside the stronger " + stronger->name + ", and so must explain " +
                    fmt(1.0 / o.later_misfit_fraction) + " times the misfit it leaves in a channel";
      }
    }
    rivals += lag_beside_delay + common_scale;
    result.message =
        "the fitted effects reduce the cost " + fmt(baseline) + " -> " + fmt(result.final_cost) +
        (over || !misfit.empty() ? " but leave more than noise" + (misfit.empty() ? std::string() : " in " + misfit)
                                 : std::string()) +
        (found.empty() ? std::string() : "; found: " + found) +
        (names.empty() ? std::string()
                       : "; " + names + verb + " tentative, not " +
                             (result.tentative.size() > 1 ? "findings (" : "a finding (") +
                             (on_trim ? std::string("what it explains lies almost all in the trim residuals, ") +
                                            "which take the model's trim as exact, not in the time histories"
                              : common ? std::string("a rotor speed off nominal fits almost as well")
                              : by_share && !unresolved.empty()
                                  ? "what it explains lies mostly where more misfit is left" +
                                        (misfit.empty() ? std::string() : ", in " + misfit) +
                                        ", or where the record's sampling does not resolve the noise, in " + unresolved
                              : misfit.empty() ? std::string("the misfit is not in one channel")
                              : by_share       ? "what it explains lies mostly where more misfit is left, in " + misfit
                              : ambiguous      ? "an alternative fits almost as well, and the misfit left in " + misfit +
                                                     " may be what tells them apart"
                              : indistinct     ? std::string("its values lie within 2 calibrated sigma of the base's")
                                               : std::string("a rival fits a misfit channel to the noise")) +
                             (ambiguous && (by_share || misfit.empty())
                                  ? std::string("; or an alternative fits almost as well")
                                  : std::string()) +
                             ")") +
        rivals + "; " + result.residual.text;
  }
  result.message += refused;
}

}  // namespace

ValidationResult validate(const FlightRecord& record, const VehicleConfig& base, const ValidationOptions& settings) {
  if (const std::string why = replay_refusal(base); !why.empty()) throw InputError(why);
  ValidationResult result;
  const ExtensionValues nominal = nominal_extension(base);
  result.extension = nominal;
  result.extended = base;
  Prepared prep;
  if (std::string why = prepare_checked(record, settings, prep); !why.empty()) {
    result.verdict = "not_identifiable";
    result.message = why;
    return result;
  }
  ExtensionValues ext = nominal;
  std::vector<Finding> findings;
  result.compatibility = sensor_side(record, prep, settings, nominal, ext, findings);
  result.gyro_pickup = prep.pickup;

  // Baseline output-error cost with the sensor model.
  const Problem pr{&prep, &base, &settings, ext, 0, {}};
  const int nres = prep.residual_count;
  result.residual_count = nres;
  std::vector<double> res_before(nres);
  ReplayOutput before;
  replay(prep, base, ext, settings, res_before.data(), &before);
  const double baseline = mean_square(res_before);
  result.baseline_cost = baseline;
  if (!before.trimmed) {
    result.verdict = "not_identifiable";
    result.message = "the model does not trim at the record's initial condition";
    return result;
  }

  const std::vector<Effect> candidates = vehicle_candidates(prep, base, settings, result.not_identifiable_effects);
  Selection sel;
  sel.current.ext = ext;
  sel.current.cost = baseline;
  sel.current.channel_cost = channel_costs(prep, res_before);
  sel.current.channel_bic = channel_bic(prep, sel.current.channel_cost, res_before, 0);
  sel.baseline_channel_bic = sel.current.channel_bic;
  forward_selection(pr, candidates, settings, baseline, sel, result.candidates);
  swap_step(pr, ext, baseline, settings, sel);
  result.selection_stop = sel.stop;
  result.replays = sel.replays;
  const ExtensionValues fitted = sel.current.ext;
  vehicle_findings(sel, prep, nominal, settings, findings);
  result.extension = sel.current.ext;
  result.extended = apply_extension(base, sel.current.ext);

  ReplayOutput after;
  std::vector<double> res_after(nres);
  replay(prep, base, sel.current.ext, settings, res_after.data(), &after);
  // The parameters the record cannot determine went back to the base's: the cost is the model's as reported.
  result.final_cost = sel.current.ext == fitted ? sel.current.cost : mean_square(res_after);
  result.residual = residual_evidence(prep, res_after);
  if (prep.pickup.detected) {
    std::ostringstream t;
    const char* axis[] = {"p", "q", "r"};
    t << "; the gyros carry " << (prep.pickup.lines.size() > 1 ? "lines" : "a line") << " that the attitudes do not:";
    for (std::size_t i = 0; i < prep.pickup.lines.size(); ++i) {
      const PickupLine& l = prep.pickup.lines[i];
      t << (i ? ";" : "") << " " << fmt(l.frequency_hz) << " Hz (amplitude";
      for (int a = 0; a < 3; ++a)
        if (l.amplitude_rad_s[a] > 0) t << " " << axis[a] << " " << fmt(l.amplitude_rad_s[a]) << " rad/s";
      t << ")";
    }
    t << ", a sensor pickup such as vibration, taken out of the segment starts but not out of the compared rates";
    result.residual.text += t.str();
    // The line is the sharper evidence: its band is its frequency within the record's resolution (1 / duration), where
    // the residual's own spectrum may not resolve it from the noise (a 10 Hz record near its Nyquist frequency).
    const double resolution_hz = 1.0 / (prep.n * prep.dt), f = prep.pickup.lines.front().frequency_hz;
    result.residual.peak_hz = f;
    result.residual.band_low_hz = f - resolution_hz;
    result.residual.band_high_hz = f + resolution_hz;
  }
  channel_results(prep, res_before, before, res_after, after, result);
  frequency_domain(prep, base, ext, before, sel.current.ext, after, result);
  calibrate(settings, prep, result.final_cost, findings);
  result.record_interval_s = prep.record_dt_s;
  result.input_interpolation_share = prep.input_interpolation_share;
  write_evidence(result, findings);
  // The final model's cost per compared channel: what the separating tests, the contests and the per-channel
  // verdict judge.
  const std::vector<double> final_channel_cost = channel_costs(prep, res_after);
  alternatives(pr, prep, sel, settings, nominal, correlation_times(prep, res_after), final_channel_cost, findings);
  contested(prep, sel, final_channel_cost, settings, findings);
  channel_attribution(pr, nominal, sel.current.ext, final_channel_cost, res_after, findings, result);
  std::stable_sort(findings.begin(), findings.end(),
                   [](const Finding& a, const Finding& b) { return a.delta_bic > b.delta_bic; });
  result.findings = findings;
  decide(settings, nominal, result);
  return result;
}

std::vector<ExplanationCost> replay_explanations(const FlightRecord& record, const VehicleConfig& base,
                                                 const std::vector<Explanation>& explanations,
                                                 const ValidationOptions& settings) {
  if (const std::string why = replay_refusal(base); !why.empty()) throw InputError(why);
  Prepared prep;
  if (std::string why = prepare_checked(record, settings, prep); !why.empty()) throw InputError(why);
  const ExtensionValues nominal = nominal_extension(base);
  ExtensionValues sensed = nominal;
  std::vector<Finding> sensor_findings;
  sensor_side(record, prep, settings, nominal, sensed, sensor_findings);
  std::vector<ExtensionValues> exts{sensed};
  std::vector<std::string> names{"none"};
  for (const Explanation& e : explanations) {
    ExtensionValues ext = sensed;
    for (const NamedValue& v : e.parameters) {
      const int j = param_index(v.key);
      if (j < 0) throw InputError(e.name + ": " + v.key + ": no effect of validate has this parameter");
      if (std::isfinite(v.value)) ext[j] = v.value;
    }
    exts.push_back(ext);
    names.push_back(e.name);
  }
  std::vector<ExplanationCost> out(exts.size());
  parallel_for(settings.threads, exts.size(), [&](std::size_t i) {
    std::vector<double> res(prep.residual_count);
    ReplayOutput replayed;
    replay(prep, base, exts[i], settings, res.data(), &replayed);
    ExplanationCost& c = out[i];
    c.name = names[i];
    c.trimmed = replayed.trimmed;
    c.cost = mean_square(res);
    const std::vector<double> per = channel_costs(prep, res);
    c.correlation_steps = correlation_times(prep, res);
    c.samples = prep.n;
    for (std::size_t k = 0; k < prep.compared.size(); ++k) {
      const int j = prep.compared[k];
      ChannelCost cc;
      cc.channel = channel_names()[kCompared[j]];
      cc.cost_before = per[k];
      cc.noise_sigma = prep.sigma[j];
      cc.noise_ratio = prep.noise_ratio[j];
      cc.noise_resolved = prep.noise_resolved[j];
      c.channels.push_back(cc);
    }
  });
  return out;
}

ExplanationComparison compare_explanations(const FlightRecord& record, const VehicleConfig& base,
                                           const std::vector<Explanation>& explanations,
                                           const std::vector<std::string>& unread,
                                           const ValidationOptions& settings) {
  ExplanationComparison out;
  out.explanations = replay_explanations(record, base, explanations, settings);
  const auto& costs = out.explanations;
  const std::vector<ChannelCost>& channels = costs.front().channels;
  std::vector<bool> read(channels.size());
  for (std::size_t k = 0; k < channels.size(); ++k)
    read[k] = channels[k].noise_resolved &&
              std::find(unread.begin(), unread.end(), channels[k].channel) == unread.end();
  if (std::none_of(read.begin(), read.end(), [](bool b) { return b; })) read.assign(read.size(), true);
  for (std::size_t k = 0; k < channels.size(); ++k)
    if (read[k]) out.read_channels.push_back(channels[k].channel);
  for (const ExplanationCost& e : costs) {
    double sum = 0;
    for (std::size_t k = 0; k < e.channels.size(); ++k)
      if (read[k]) sum += e.channels[k].cost_before;
    out.cost_read.push_back(sum / out.read_channels.size());
  }
  if (costs.size() < 2) return out;
  out.best = 1;
  for (std::size_t i = 2; i < costs.size(); ++i)
    if (out.cost_read[i] < out.cost_read[out.best]) out.best = i;
  for (std::size_t i = 1; i < costs.size(); ++i)
    if (i != out.best && (out.second == 0 || out.cost_read[i] < out.cost_read[out.second])) out.second = i;
  out.base_is_better = out.cost_read.front() < out.cost_read[out.best];
  if (out.second == 0) return out;
  out.runner_up_ratio = out.cost_read[out.second] / out.cost_read[out.best];
  // A structural misfit's coloured residual is not n independent pieces of evidence: n / tau per channel.
  const ExplanationCost& b = costs[out.best];
  out.evidence = 0.0;
  for (std::size_t k = 0; k < b.channels.size(); ++k)
    if (read[k])
      out.evidence += b.samples / std::max(b.correlation_steps[k], 1.0) *
                      std::log(std::max(costs[out.second].channels[k].cost_before, 1e-300) /
                               std::max(b.channels[k].cost_before, 1e-300));
  out.decisive = out.evidence >= settings.alternative_bic;
  return out;
}

}  // namespace helisim::validation
