#pragma once
/// @file validate.hpp
/// Model validation against flight data (the thesis's Chapter 7 as an algorithm). Pure: no file I/O.
///
/// The model is the plant of a vehicle configuration (libs/plant: airframe, actuators, yaw damper, steady wind, ground
/// effect, the gyros' deterministic response), stepped with plant::step at half the analysis grid, the record's height
/// channel as the measured CG height for the ground effect; the candidate effects are keys of that configuration
/// (extensions.hpp), and the result is a configuration (ValidationResult::extended).
///
/// 1. **Data compatibility** (flight-path reconstruction of the attitudes): over windows of 0.5 s the measured change
///    of the Euler angles must equal the integral of the Euler kinematics (3-2-1, e.g. Stevens & Lewis Eq. 1.4-4)
///    of the true rates, p = p_m + tau dp_m/dt - b (inverse of the first-order gyro filter, bias b). This is linear in
///    (b_p, b_q, b_r, tau), solved by least squares with covariance sigma^2 (H^T H)^-1: sensor_bias and sensor_filter
///    are sensor-side, told apart from the vehicle before any model is fitted.
/// 2. **Trim at the record's start**: the extended plant is trimmed (plant::trim) at the ground velocity of the first `steady_s`
///    seconds; the recorded controls and attitudes minus the model's trim are residuals (weighted as the
///    steady samples they average), and the model is driven by the recorded control deviations from their start.
///    A start that is not an equilibrium (a closed-loop hover: the start means are off the trim by their standard
///    error) drifts; its mean derivative over the window, c = A (y0 - x*) + B (u0 - u*) for the linearized plant, is
///    put back as a command and a pitch/roll reference offset (MAP against c's noise and the start means' error).
/// 3. **Output error on short segments**: every `segment_s` the measured states re-initialise the model (deviations
///    from the record's start added to the model's trim), so that unstable hover modes cannot diverge; unmeasured
///    states (control rotor) run on. Residuals (y_model - y_measured)/sigma_c per channel, with sigma_c the noise level
///    from the third differences of the record (E[(d^3 e)^2] = 20 sigma^2 for white noise), through a Huber
///    transform. Fitted with Ceres (bounded Levenberg-Marquardt, numeric Jacobian). Covariance: a sandwich with the
///    segment as block, Cov = M^-1 W M^-1, M = J^T J, g_s = J_s^T e_s (Liang & Zeger 1986), because a segment's
///    residuals share its re-initialisation error (Morelli & Klein 1997: white-noise bounds of output error are too
///    small), and W the long-run variance of the segment scores (Newey & West 1987, Bartlett weights, lag
///    floor(4 (S/100)^(2/9)) >= 1, small-sample factor S/(S-k)), because the unmeasured states run on across a
///    re-initialisation and a structural misfit colours the residual over seconds. The calibrated sigma adds a
///    systematic floor that grows with the misfit left beyond noise (ValidationOptions::floor_range_fraction).
/// 4. **Selection**: each candidate effect is screened on its grid of starts, the best `refine_candidates` refined;
///    the channel BIC = sum_c n ln J_c + sum r_trim^2 + k ln N (Schwarz 1978 with one unknown noise variance per
///    compared channel, profiled: Maine & Iliff, NASA RP-1168, 1986), a minimum cost reduction and a robust
///    Wald test (the effect's values against the base's on the long-run-variance covariance, at min_wald_sigma)
///    decide which are real; greedy forward selection adds a second effect when one does not explain it, and a swap
///    step replaces each accepted effect by each runner-up when the set still leaves more than noise (lowest BIC
///    kept). A finding is tentative when one of those rivals (or the set without it) fits to the noise a channel the
///    final model misfits (Finding::contested_by). ground_effect is not fitted (and listed in
///    not_identifiable_effects) without h_agl or without height changes near the ground.
/// 5. **Frequency domain**: Welch estimates (Hann windows, 50 % overlap) of H = G_xy/G_xx with coherence
///    gamma^2 = |G_xy|^2/(G_xx G_yy) per axis, beside the linearized model's response, the CIFER-style cost
///    J = 20/n sum W_gamma [(|H_m|_dB - |H_c|_dB)^2 + 0.01745 (angle H_m - angle H_c)_deg^2],
///    W_gamma = (1.58 (1 - exp(-gamma^2)))^2 (Tischler & Remple, Eq. 12.2), and the first-order-plus-delay fit
///    H = b exp(-s T_d)/(s - a) of Table 7.2 (thesis Eq. 7.3, 7.7).

#include <limits>
#include <string>
#include <vector>

#include "helisim/parameter_file/vehicle.hpp"
#include "helisim/validation/extensions.hpp"
#include "helisim/validation/record.hpp"

namespace helisim::validation {

struct ValidationOptions {
  double grid_dt_s = 0.02;      ///< analysis grid (the record is interpolated onto it)
  double steady_s = 2.0;        ///< steady flight at the record's start
  double segment_s = 2.0;       ///< output-error segment length
  double trim_sigma_rad = 0.002;///< uncertainty of a trim control or attitude, per steady sample
  double huber_delta = 3.0;     ///< residuals beyond this many sigma grow linearly
  double min_gain = 0.10;       ///< a vehicle-side effect must cut the cost by this fraction
  double bic_threshold = 10.0;  ///< ... and lower the channel BIC by at least this much
  /// ... and its values differ from the base's by this many sigma of the long-run-variance covariance (robust Wald
  /// test against the chi^2 quantile of the same tail probability; the sensor side's 5 sigma).
  double min_wald_sigma = 5.0;
  double unexplained_cost = 4.0;///< final cost above this (noise level = 1) is not explained
  double misfit_channel_cost = 2.0;  ///< a channel whose final cost is above this is misfit (twice the noise power)
  /// A vehicle-side effect whose cost reduction lies more than this share in misfit channels is tentative.
  double misfit_share = 0.5;
  /// A misfit channel counts towards an effect's misfit_share when the misfit it leaves there (final cost - 1) is
  /// above this fraction of what it explains there: 1 for the strongest finding (it explains less than it leaves);
  /// for one that entered after a stronger one, later_misfit_fraction. That one was fitted to what the first left,
  /// most of which, in a record from another model, is the structural misfit: it must explain twice what it leaves
  /// (2/3 of the channel's misfit), not only more than half (record 94198703, docs/validation.md thirteenth part).
  double later_misfit_fraction = 0.5;
  /// A vehicle-side effect with more than this share of its gain in the trim residuals (Finding::trim_share) is
  /// tentative: its evidence is the model's trim, not the time histories. Measured on the independent records: true
  /// findings at most 0.88 (10 Hz input_scale), the wrong input_scale of 10 Hz rotor_speed records 0.998-1.
  double max_trim_share = 0.95;
  /// A rotor speed off nominal scales every control's power together (blade element: n^2 on the thrust and the
  /// flapping moments, the tail rotor's on its gearing), which input_scale's four scales reproduce. An input_scale
  /// finding whose scales all move the same way (none beyond 2 calibrated sigma on the other side of 1) is tentative
  /// when rotor_speed alone fits the record to within this fraction of input_scale's single-fit cost: the two
  /// differ then only in the trim residuals, which take the model's trim as exact. On the 100 Hz independent
  /// rotor_speed records named input_scale (6400, 6600, 7000, 7007: n = 1.06-1.09) rotor_speed's cost was 0.986-1.039
  /// of input_scale's; on the 17 of 130 true input_scale records whose scales all moved one way, 1.205-1.98
  /// (docs/validation.md, issue 13 fourteenth part). 0.1 lies between, clear of both (at 0.05 the fresh machine's
  /// build named input_scale confidently on 6600).
  double common_scale_cost_margin = 0.1;
  /// A finding is contested (tentative) when a rival fits a misfit channel to at most misfit_channel_cost and to at
  /// most 1/contest_ratio of the final model's cost there (2: half the residual power; the misfit threshold's factor).
  double contest_ratio = 2.0;
  /// An effect added beside accepted ones may raise no channel they fit to the noise (cost at most
  /// misfit_channel_cost) by more than this factor: a second effect that trades such a channel for a misfit one
  /// (the lag beside a delay, shaving the yaw rate's structural misfit at the price of p and q) is not taken. 1.5 is
  /// ten times the relative scatter of a channel's mean square over 18 s at 50 Hz (sqrt(2/900) = 0.047).
  double max_channel_worsening = 1.5;
  int max_effects = 2;          ///< vehicle-side effects combined at most
  /// A second effect is searched, and the swap step run, when the cost left is above this (the nominal records of the
  /// seeded batch end at 0.8-1.4: noise plus the error of the re-initialised states; at 4, the first part's value, a
  /// second effect behind a strong first one was never looked for).
  double combination_cost = 1.5;
  /// Candidates tried as a second effect (and in the swap step). 6 since issue 13 added three effects: with 4, the
  /// delay behind a yaw damper (validate_cli_test's record) ranked sixth alone, behind input_scale and sensor_scale.
  int combination_candidates = 6;
  int refine_candidates = 3;    ///< first round: all screened on their grid of starts, this many refined by LM
  int max_iterations = 12;      ///< Levenberg-Marquardt iterations per fit
  int threads = 2;              ///< candidate fits run in parallel on this many threads
  double alternative_bic = 10.0;///< single fits within this BIC of the first finding are listed as its alternatives
  /// A parameter whose one sigma exceeds this fraction of its range is not identifiable (Fisher information too small).
  double max_sigma_fraction = 0.25;
  /// Systematic floor of the vehicle side's calibrated uncertainty (Finding::uncertainty_calibrated): the structural
  /// mismatch the sandwich cannot see (a bias of the pseudo-true parameter, not a variance), grown with the misfit the
  /// final model leaves beyond noise, J - 1 (J the final cost, noise = 1), in units of the parameter's search range:
  /// sigma_cal^2 = sigma^2 + max(J - 1, 0) (floor_range_fraction * range)^2.
  /// 0.0164 is trained on independent records (tests/validation/independent_records.py, batch seed 41, 42 records,
  /// 66 vehicle-side estimates): the 0.95 quantile of the value each estimate needs to hold its truth inside +-2
  /// sigma_cal (bench/coverage_floor.py --train; docs/validation.md "Issue 13, fourth part"), tested on other seeds.
  double floor_range_fraction = 0.0164;
  /// The sensor side's constant floors (the kinematic fit has no cost in noise units to grow them with), trained on
  /// independent records the same way: batch seeds 43 (clean) and 44 (gusts, coloured gyro noise), 15 records each
  /// of sensor_bias and sensor_scale, 90 estimates each (bench/coverage_floor.py --train, 0.95 quantile), tested on
  /// seeds 61 and 62 (docs/validation.md, issue 13 seventh part). A gyro bias [rad/s] needs almost none beside the
  /// jackknife sigma; a scale factor [-] 0.0029. The gyro filter's time constant gets none.
  double bias_floor_rad_s = 1.1e-5;
  double scale_floor = 0.0029;
  /// Floors of a record coarser than the analysis grid (record interval above grid_dt_s): the fit drives the model
  /// with the linear interpolation of the recorded inputs, and what an input did between its samples (a pilot's or
  /// an autopilot's jitter above the record's Nyquist frequency, an edge between two samples) is an error in the
  /// regressor that the sandwich takes as known. Errors in variables bias a gain towards zero (regression dilution:
  /// Fuller, Measurement Error Models, 1987, sec. 1.1): on 30 independent 10 Hz input_scale records the cyclic
  /// scales came out low in 59 of 60 (by up to 22 %), the pedal's in 29 of 30 (up to 26 %). Its size per channel grows
  /// with the record's own
  /// ValidationResult::input_interpolation_share s (the midpoint test); an input scale k reaches it through the part of
  /// its estimate the time histories carry, h (Finding::history_information_share: the collective's scale, which the
  /// hover trim fixes, came out within 2.5 % at h = 0.01-0.29):
  ///   input_scale:  sigma_cal^2 += (interpolation_scale_floor * s * h * k)^2
  ///   time_delay:   sigma_cal^2 += (interpolation_delay_floor * record interval * sqrt(s))^2
  /// (an edge between samples is timed to within the interval; a smooth input, s near 0, to much better). Each the
  /// 0.95 quantile of what the estimates need to hold their truth inside +-2 sigma_cal, trained on 10 Hz independent
  /// records (batch seeds 71 and 72: 80 scale, 64 delay estimates), tested on the 10 Hz table (seed 63):
  /// docs/validation.md, "Issue 13, fourteenth part". b1's scale, about 4.5 % low whatever its h (its trim residual
  /// takes r50's b1 trim as exact, which differs from the printed model's), sets the scale's quantile.
  double interpolation_scale_floor = 0.64;
  double interpolation_delay_floor = 0.27;
  std::vector<Effect> candidates;  ///< empty: every effect
};

struct NamedValue {
  std::string key;
  double value = 0.0;
};

/// A parameter the record cannot determine, and why: its input channel never moves, the Fisher information is too
/// small (one sigma of the sandwich covariance above a quarter of its range, or the information matrix singular), or
/// the fit ends at a bound of its range.
struct NotIdentifiable {
  std::string parameter, reason;
};

/// Another explanation of the same record that fits almost as well: its BIC within `alternative_bic` of the
/// finding's (`reason` "bic"), or rotor_speed beside an input_scale finding whose scales move together and which it
/// fits to within `common_scale_cost_margin` of the cost ("common_scale": the BIC margin is exceeded, mostly in the
/// trim residuals, which take the model's trim as exact).
struct Alternative {
  std::string effect;
  std::string reason = "bic";           ///< why it is listed: "bic" or "common_scale"
  double cost = 0.0;
  double delta_bic = 0.0;               ///< BIC of the alternative minus the finding's
  /// ... with each channel's n log J over its effective residuals n / tau (tau the residual's integrated
  /// autocorrelation time: 1 for white noise); listed when either is below alternative_bic. NaN for "common_scale".
  double delta_bic_effective = 0.0;
  std::vector<NamedValue> parameters;
  /// The input that separates the two best (a doublet on the channel where the two fitted models' responses differ
  /// most, in units of the record's noise), in `helisim simulate --input` form, and that difference.
  std::string separating_input;
  double separation = 0.0;              ///< RMS difference of the two models' responses to it [noise sigmas]
};

/// A rival that fits a channel to the noise where the final model leaves it misfit (validate's contested()): the
/// final set with the finding replaced by `effect`, refitted.
struct Contest {
  std::string effect;
  std::string channel;                  ///< the channel, e.g. "p"
  double channel_cost = 0.0;            ///< that channel's cost in the final model (noise = 1)
  double rival_channel_cost = 0.0;      ///< ... with the rival in place of the finding
  double rival_cost = 0.0;              ///< the rival model's whole cost
  std::vector<NamedValue> parameters;   ///< the rival effect's fitted values (none for effect "none": the set
                                        ///< refitted without the finding)
};

struct Finding {
  Effect effect = Effect::kTimeDelay;
  std::string name;
  std::vector<NamedValue> parameters;   ///< estimates, keys ending in the unit; NaN when not identifiable
  std::vector<NamedValue> uncertainty;  ///< one-sigma, NaN when the covariance is rank deficient or not identifiable
  /// One-sigma with the segments' scores taken as independent (the covariance before issue 13's long-run variance),
  /// for comparison; the sensor side's findings have none.
  std::vector<NamedValue> uncertainty_independent_segments;
  /// One-sigma with the systematic floor (ValidationOptions::floor_range_fraction, bias_floor_rad_s): the
  /// uncertainty to take the +-2 sigma interval from. NaN where `uncertainty` is.
  std::vector<NamedValue> uncertainty_calibrated;
  std::vector<NamedValue> systematic_floor;  ///< the floor alone, sqrt(sigma_cal^2 - sigma^2)
  /// Per parameter, the share of the estimate that the compared time histories carry, (M^-1 M_h)_jj at the final fit
  /// (M = J^T J, M_h its part over the histories; the rest from the six trim residuals): a bias of the histories' own
  /// estimate reaches the reported value times this. In [0, 1]; NaN when not identifiable or not refined.
  std::vector<NamedValue> history_information_share;
  std::vector<NotIdentifiable> not_identifiable;
  std::vector<Alternative> alternatives;
  double cost_before = 0.0, cost_after = 0.0, gain = 0.0;
  double delta_bic = 0.0;               ///< channel BIC before - after (significance)
  /// Vehicle side: per compared channel, the final model's cost with this effect's parameters at the base's values
  /// minus with them fitted (what the effect explains in that channel).
  std::vector<NamedValue> channel_cost_reduction;
  /// Share of the positive reductions that lies in channels the final model still misfits
  /// (ValidationResult::misfit_channels) by more than this effect explains there (final cost - 1 > reduction; for a
  /// finding with a stronger one beside it, > ValidationOptions::later_misfit_fraction of the reduction), or in
  /// channels whose noise the record does not resolve (ValidationResult::unresolved_noise_channels); 0 when none is.
  double misfit_share = 0.0;
  /// Vehicle side: the share of what this effect explains (the final model's summed squared residuals with its
  /// parameters at the base's values minus with them fitted) that lies in the trim residuals rather than the
  /// time histories: trim / (max(histories, 0) + trim), 0 when the trim gains nothing, 1 when the histories gain
  /// nothing.
  double trim_share = 0.0;
  /// Rivals that fit to the noise a channel the final model misfits; a vehicle-side finding with any is tentative.
  std::vector<Contest> contested_by;
  std::string evidence;
};

/// One candidate fitted alone (first round of the selection), ranked by the cost it leaves.
struct CandidateFit {
  std::string name;
  double cost = 0.0, gain = 0.0, delta_bic = 0.0;
};

/// Why forward selection took no further effect: `reason` no_candidate (none left to fit), bic (the best one lowers
/// the channel BIC by less than bic_threshold), gain (it cuts the cost by less than min_gain), price (beside the
/// accepted effects it raises a channel they fit to the noise by more than max_channel_worsening), resolution (a
/// time_delay whose longest delay is shorter than half the record's sample interval), wald (its values
/// differ from the base's by less than min_wald_sigma), noise (the cost left is within combination_cost), or
/// max_effects; `effect` the best candidate of that round (empty for noise and max_effects), `detail` in words.
struct SelectionStop {
  std::string reason, effect, detail;
};

struct ChannelCost {
  std::string channel;
  double theil_before = 0.0, theil_after = 0.0;  ///< Theil inequality coefficient, 0 perfect, 1 worst
  double cost_before = 0.0, cost_after = 0.0;    ///< mean squared weighted residual
  /// The channel's noise level (its unit: m/s, rad/s, rad), from the record's third differences with a floor; the
  /// same estimate on every second sample over it; and whether the record resolves the noise (that ratio at most 1.5:
  /// where it is above, the signal leaks into the estimate and the channel's cost is a lower bound).
  double noise_sigma = 0.0, noise_ratio = 1.0;
  bool noise_resolved = true;
};

struct AxisResponse {
  std::string input, output;
  std::vector<double> freq_hz, coherence, gain_db, phase_deg;  ///< measured (Welch)
  std::vector<double> model_gain_db, model_phase_deg;          ///< nominal model
  std::vector<double> final_gain_db, final_phase_deg;          ///< extended model
  double cifer_before = 0.0, cifer_after = 0.0;                ///< CIFER-style J over coherent bins
  int coherent_bins = 0;
  /// First-order plus delay b exp(-s T_d)/(s - a) (Table 7.2), measured and nominal model; valid when fitted.
  bool fod_valid = false;
  double fod_a_1_s = 0, fod_b = 0, fod_delay_s = 0;
  double fod_model_a_1_s = 0, fod_model_b = 0, fod_model_delay_s = 0;
};

/// A narrowband line the gyros carry and the attitudes do not: a sensor-side pickup (rotor or engine vibration on the
/// IMU), found by kinematic consistency before any model is fitted. Per Euler axis the attitude less the running
/// trapezoid of the gyros' Euler rates, e(t) = theta_m(t) - integral E(phi, theta) omega_m dt, holds the vehicle's
/// motion only through the gyros' bias, scale and lag (taken out, where slow, by a quadratic per segment); a pickup
/// A sin(2 pi f t + phi) in omega_m leaves -A / (2 pi f) cos(2 pi f t + phi) there. The line is the frequency in
/// [1.5 Hz, 0.4 times the record's and the grid's sample rate] that most reduces the summed e variance (Schuster's
/// periodogram with the segment trends projected out). The statistic per axis is the reduction over twice the
/// remaining variance, times the record's independent samples per grid point (at most 1): an exponential of mean 1 at
/// each frequency without a line, so about ln(frequencies) at the largest (6-10 on the independent generator's
/// nominal records, up to 21 with a gyro scale error). The line is detected when on some axis the statistic is at
/// least 25, at least 12.5 in each half of the record (a stationary line, not one manoeuvre), and the line's
/// amplitude in the attitude itself is below its amplitude in e (motion_ratio below 1: the vehicle's own motion at
/// f, a sine dwell say, is in the attitude, and its kinematic error, a scale error's or the trapezoid's on a coarse
/// record, is a fraction of it). Axes with a statistic of at least 9 hold it; a line found, the search repeats. The fitted line is taken out of the
/// rates that re-initialise the model's segments and out of the kinematic fit (Compatibility); the compared rates
/// keep it, so the residual still shows it (the record stays `unexplained`, with the line's band) while no vehicle
/// candidate is fitted to segment starts that carry it.
struct PickupLine {
  double frequency_hz = 0.0;
  /// The line's amplitude per Euler axis (roll, pitch, yaw; about p, q, r near hover) [rad/s]; 0 where not held.
  double amplitude_rad_s[3] = {0, 0, 0};
  /// The detection statistic per axis (see above; 0 for an axis without its attitude channel).
  double statistic[3] = {0, 0, 0};
  /// The line's amplitude in the attitude over its amplitude in e (a pickup: well below 1; detected only below 1).
  double motion_ratio[3] = {0, 0, 0};
  /// The line in e per Euler axis: c cos(2 pi f t) + s sin(2 pi f t), t the record's time [rad].
  double cos_rad[3] = {0, 0, 0}, sin_rad[3] = {0, 0, 0};
};
struct GyroPickup {
  bool detected = false;
  /// The lines detected, strongest first: after each, it is taken out of e and the search repeats (at most 3 lines:
  /// a rotor's 1/rev and 2/rev, a tail rotor's), away from the lines found by more than 1 / duration.
  std::vector<PickupLine> lines;
  /// The first search's best line, detected or not: how far the record is from a detection.
  PickupLine strongest;
};

/// The kinematic fit of the gyros' bias, scale factor and first-order lag (data compatibility: Klein & Morelli,
/// Aircraft System Identification, ch. 10). The gyros measure omega_m = lowpass((1 + s) omega + b); within each 1 s
/// window the measured attitudes (less their window mean) are matched by the running integral of the Euler
/// kinematics of omega = (omega_m + tau omega_m' - b) / (1 + s) (less its mean), on the record's own samples, solved by
/// Gauss-Newton; sigma is the delete-one-window jackknife's. A finding is made when the fit differs
/// from the base configuration's [sensors.gyro] bias, scale_factor and lowpass_cutoff_hz by more than 5 sigma (and
/// 0.003 rad/s, 0.02, and for the lag 4 ms and half the record's sample interval). Without a heading channel r's
/// scale shows only through the attitudes' small-angle coupling: it is held at the base's value and
/// `scale_identifiable[2]` is false.
struct Compatibility {
  bool valid = false;
  double bias_rad_s[3] = {0, 0, 0}, bias_sigma_rad_s[3] = {0, 0, 0};
  double scale[3] = {0, 0, 0}, scale_sigma[3] = {0, 0, 0};  ///< s per axis p, q, r (0: exact)
  bool scale_identifiable[3] = {true, true, true};
  double filter_time_constant_s = 0, filter_sigma_s = 0;
  /// Mean squared attitude-increment residual [rad^2] with the base's gyro model and with the fitted one.
  double cost_before = 0, cost_after = 0;
  int windows = 0;
};

struct Trace {
  std::string channel;
  std::vector<double> measured, before, after;  ///< deviations from the record's start, on the grid
};

/// Where the residual is left: the channels that carry it, its spectral peak and the band around it (half the peak's
/// power), and the segments with the largest cost. With a gyro pickup (GyroPickup) detected, the peak and band are the pickup line's:
/// its frequency +- 1 / duration.
struct ResidualEvidence {
  std::vector<std::string> channels;         ///< worst first (cost after above 2, at most 3)
  double peak_hz = 0.0, band_low_hz = 0.0, band_high_hz = 0.0;
  struct Segment {
    double start_s = 0.0, end_s = 0.0, cost = 0.0;
  };
  std::vector<Segment> segments;             ///< worst first (at most 3, cost above twice the median)
  /// Channels whose noise the record does not resolve and whose residual's Welch spectrum peaks at more than 100
  /// times its median below the record's Nyquist frequency: a coherent oscillation, not noise (a misfit channel;
  /// the record is then `unexplained`). The band above is the strongest one's.
  struct Coherent {
    std::string channel;
    double peak_hz = 0.0, peak_to_median = 0.0;
  };
  std::vector<Coherent> coherent;
  std::string text;                          ///< in words
};

/// A candidate the record cannot identify (and so was not fitted), with the reason.
struct UnidentifiableEffect {
  std::string name, reason;
};

struct ValidationResult {
  std::string verdict;   ///< explained | no_significant_discrepancy | unexplained | not_identifiable
  std::string message;   ///< why, in words
  double baseline_cost = 0.0, final_cost = 0.0;  ///< mean squared weighted residual (1 = noise level)
  std::vector<Finding> findings;                 ///< by significance
  /// Vehicle-side effects fitted and kept in the extended model but not findings: those whose cost reduction lies
  /// mostly (Finding::misfit_share above ValidationOptions::misfit_share) in channels the final model still misfits
  /// by more than the effect explains there, where a misfit no candidate explains remains (an effect can absorb part of it: on nominal records of the independent
  /// generator, a confident wrong effect); and every one when the final cost is above unexplained_cost with no
  /// channel misfit (the trim residuals). Effects that explain the other channels stay findings. Sensor-side
  /// findings (the kinematic fit does not depend on the model) stay in `findings`.
  std::vector<Finding> tentative;
  /// The compared channels whose final cost is above ValidationOptions::misfit_channel_cost, worst first.
  std::vector<std::string> misfit_channels;
  /// The compared channels whose noise the record's sampling does not resolve (ChannelCost::noise_resolved): what a
  /// vehicle-side effect explains there counts towards its misfit_share like what it explains in a misfit channel.
  std::vector<std::string> unresolved_noise_channels;
  ExtensionValues extension{};                    ///< the extended model's values
  VehicleConfig extended;                        ///< the extended configuration: apply_extension(base, extension)
  std::vector<CandidateFit> candidates;          ///< every vehicle-side candidate alone, best first
  SelectionStop selection_stop;                  ///< why forward selection ended (before the swap step)
  std::vector<UnidentifiableEffect> not_identifiable_effects;  ///< candidates left out: the record cannot show them
  ResidualEvidence residual;                     ///< where the final model still misses the record
  std::vector<ChannelCost> channels;
  std::vector<AxisResponse> axes;
  Compatibility compatibility;
  GyroPickup gyro_pickup;  ///< a line the gyros carry and the attitudes do not (not detected: all zero)
  /// Trim mismatch: recorded minus model (coll_mr, b1, a1, coll_tr, theta, phi) [rad], before and after.
  std::vector<NamedValue> trim_offset_before, trim_offset_after;
  /// The record's mean sample interval [s].
  double record_interval_s = 0.0;
  /// Per input channel (coll_mr, b1, a1, coll_tr), after the steady start: the mean square of what the linear
  /// interpolation of its two neighbours misses of each sample, u_k - u_lin(t_k), over 1.5 times the mean square of
  /// the input's deviation from its start mean. 1 for white noise (E[(u_k - (u_k-1 + u_k+1)/2)^2] = 1.5 sigma^2), 0
  /// for a straight line; what an input does between the record's samples scales with it.
  std::array<double, kControlCount> input_interpolation_share{};
  std::vector<double> grid_time_s;
  std::vector<Trace> traces;
  int residual_count = 0;
  int replays = 0;  ///< model replays spent (work measure)
};

/// ValidationResult::input_interpolation_share of the record's inputs over its samples after `from_s` (validate: the
/// record's start plus ValidationOptions::steady_s), each input's start mean taken over the samples up to it:
///   s = sum (u_k - u_lin(t_k))^2 / (1.5 sum (u_k - u0)^2),  u_lin the line through (t_k-1, u_k-1), (t_k+1, u_k+1).
/// White noise gives 1, a sine of angular frequency w at interval h (1 - cos w h)^2 / 1.5, a straight line 0.
std::array<double, kControlCount> input_interpolation_share(const FlightRecord& record, double from_s);

/// Validates `base` against the record. Throws InputError ("key: reason") when the configuration's plant cannot be
/// replayed (replay_refusal()).
ValidationResult validate(const FlightRecord& record, const VehicleConfig& base, const ValidationOptions& settings = {});

/// One explanation of a record: extension parameters by their keys (extension_param_table()), every other at the
/// base's value; e.g. a finding or an alternative of an earlier validation.
struct Explanation {
  std::string name;
  std::vector<NamedValue> parameters;  ///< NaN: the base's value (a parameter the earlier record did not determine)
};

/// A record replayed with one explanation: its cost (noise level 1) over all compared channels and per channel.
struct ExplanationCost {
  std::string name;
  bool trimmed = true;                 ///< false: the model does not trim at the record's start (cost 30^2 per residual)
  double cost = 0.0;
  std::vector<ChannelCost> channels;   ///< cost_before the channel's mean square, noise_resolved as validate's
  /// Per channel (as `channels`) the residual's integrated autocorrelation time in grid steps (1 for white noise):
  /// `samples` / it is the channel's effective number of independent residuals.
  std::vector<double> correlation_steps;
  int samples = 0;                     ///< grid points per channel
};

/// A test flight replayed with each explanation, fitting nothing (validate --compare): the record's sensor side is
/// estimated first, as for validate's baseline, then each explanation's values are put into the base's extension and
/// the record replayed once. The first entry is the base itself ("none"). Throws InputError ("key: reason") for a
/// parameter key no extension has, a configuration that cannot be replayed, or a record validate would not take.
std::vector<ExplanationCost> replay_explanations(const FlightRecord& record, const VehicleConfig& base,
                                                 const std::vector<Explanation>& explanations,
                                                 const ValidationOptions& settings = {});

/// A test flight read against an earlier validation's explanations (validate --compare): replay_explanations(), each
/// explanation's mean cost over the channels read (those not in `unread`, the earlier final model's misfit and
/// unresolved channels, and resolved in this record; every channel when none is left), the best and the next, and
/// the evidence for the best over the next as validate weighs its alternatives: sum over the channels read of
/// (n / tau) ln(J_next / J_best), tau the best's residual correlation time there, decisive at alternative_bic.
struct ExplanationComparison {
  std::vector<ExplanationCost> explanations;  ///< [0] the base ("none"), then the explanations in their order
  std::vector<std::string> read_channels;
  std::vector<double> cost_read;              ///< per explanation
  std::size_t best = 0;                       ///< the explanation (not the base) of lowest cost_read
  std::size_t second = 0;                     ///< the next one; 0 when there is only one explanation
  double runner_up_ratio = std::numeric_limits<double>::quiet_NaN();  ///< cost_read[second] / cost_read[best]
  double evidence = std::numeric_limits<double>::quiet_NaN();
  bool decisive = false;
  bool base_is_better = false;                ///< the base predicts the flight better than the best explanation
};

ExplanationComparison compare_explanations(const FlightRecord& record, const VehicleConfig& base,
                                           const std::vector<Explanation>& explanations,
                                           const std::vector<std::string>& unread,
                                           const ValidationOptions& settings = {});

}  // namespace helisim::validation
