// The AHRS's attitude error against the truth (docs/sensors.md's table): the Figure 8.3 experiment of
// docs/nn_control.md (60 s, diagonal inversion model x5, the plant with servos, turbulence and noisy sensors) flown
// on the true attitude plus noise and on the complementary filter (sensors/ahrs.hpp), gravity-referenced and
// GPS-velocity aided, in hover (no command), through
// the pitch-rate doublets, and through them with a gyro-bias failure at 30 s. Prints RMS and largest attitude error
// and the pitch-rate tracking RMS with the NN off and on, and the Figure 8.3 ratio (NN on / off, q).
// and on the EKF (sensors/ahrs_ekf.hpp), GPS-velocity aided and gravity-referenced.
// Usage: ahrs_accuracy [duration_s=60] [seed=1] [first_source=0] [last_source=4]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "helisim/flight_model/constants.hpp"
#include "helisim/nn_control/nn_experiment.hpp"

int main(int argc, char** argv) {
  using namespace helisim;
  const double duration_s = argc > 1 ? std::atof(argv[1]) : 60.0;
  const unsigned long long seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1ull;
  if (!(duration_s > 35.0 && duration_s <= 3600.0)) {
    std::fprintf(stderr, "ahrs_accuracy: duration_s must be in (35, 3600]\n");
    return 2;
  }
  const VehicleConfig vehicle = *preset_vehicle("r50");
  const NnNominalHover nominal = nn_nominal_hover(vehicle, 10.0);
  std::printf("| attitude source | flight | NN | RMS error phi, theta, psi [deg] | max error [deg] | q tracking RMS "
              "[rad/s] |\n|---|---|---|---|---|---|\n");
  // Truth + noise, the complementary filter on gravity and GPS-velocity aided, the EKF GPS-velocity aided and on gravity.
  const char* names[] = {"truth + noise", "complementary filter", "filter, GPS-velocity aided", "EKF, GPS-velocity aided",
                         "EKF, gravity-referenced"};
  const int first = argc > 3 ? std::atoi(argv[3]) : 0, last = argc > 4 ? std::atoi(argv[4]) : 4;
  for (int source = first; source <= last; ++source) {
    for (const char* flight : {"hover", "doublets", "doublets + gyro bias jump"}) {
      double q_rms[2] = {0, 0};
      for (const bool nn : {false, true}) {
        NnExperimentOptions o;
        o.duration_s = duration_s;
        o.seed = seed;
        o.nn_enabled = nn;
        o.ahrs_estimator = source == 0   ? sensors::AhrsEstimator::kOff
                           : source <= 2 ? sensors::AhrsEstimator::kMahony
                                         : sensors::AhrsEstimator::kEkf;
        o.ahrs_gps_aiding = source == 2 || source == 3;
        if (std::string(flight) == "hover") o.doublet_amplitude_rad_s = 0.0;
        // 1 deg/s on every axis at 30 s: 10x the R-50 gyro's turn-on bias (docs/sensors.md).
        if (std::string(flight).find("bias") != std::string::npos)
          o.gyro_bias_jump_rad_s = Eigen::Vector3d::Constant(kPi / 180.0);
        const NnExperimentResult r = run_nn_experiment(vehicle, nominal, nominal.config, o);
        const double d = 180.0 / kPi;
        q_rms[nn] = r.tracking_rms_rad_s[1];
        std::printf("| %s | %s | %s | %.3f, %.3f, %.3f | %.3f, %.3f, %.3f | %.4f%s |\n",
                    names[source],
                    flight, nn ? "on" : "off",
                    d * r.attitude_error_rms_rad[0], d * r.attitude_error_rms_rad[1], d * r.attitude_error_rms_rad[2],
                    d * r.attitude_error_max_rad[0], d * r.attitude_error_max_rad[1], d * r.attitude_error_max_rad[2],
                    r.tracking_rms_rad_s[1], r.finite ? "" : " (diverged)");
      }
      if (std::string(flight) != "hover")
        std::printf("|  | %s | on / off | q ratio %.3f | | |\n", flight, q_rms[1] / q_rms[0]);
    }
  }
  return 0;
}
