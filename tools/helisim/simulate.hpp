#pragma once
// `helisim simulate`: a time history of the whole plant (libs/plant) from its trim, in-process and open loop: the
// trim's controls plus the scripted inputs. `--bare` flies the thesis's bare airframe; `--scenario FILE` takes the
// same scenario files as `helisim run` (duration, seed, aircraft, initial height, inputs, wind, terrain), so that
// `simulate --scenario F --out A.h5` and `run --lockstep --scenario F --controller open-loop --out B.h5` record the
// same truth.
#include <ostream>
#include <string>
#include <vector>

#include "helisim/analysis/analysis.hpp"
#include "vehicle_cli.hpp"

namespace helisim::cli {

struct SimulateOptions {
  double duration_s = 20.0;
  double dt_s = 0.01;
  int substeps = 1;
  std::vector<std::string> inputs;  ///< step|doublet|sine|chirp specs (deviations from the trim)
  std::string input_file;           ///< CSV of deviations t, coll_mr, b1, a1, coll_tr
  std::string csv;                  ///< time history: t, commands, u ... psi
  std::string out;                  ///< HDF5 dataset: the recorder's tables (truth, actuators, environment, sensors)
  bool linear = false;              ///< the plant's linear model about the trim instead
  bool sensors = false;             ///< also the sensors' output equation (CSV columns, the dataset's sensors table)
  long seed = 1;                    ///< turbulence and sensor noise
  std::string scenario;             ///< a scenario file (helisim run's)
  TrimTarget target;                ///< the trim to start from (SI)
  double altitude_agl_m = -1.0;     ///< >= 0: the CG this high above the terrain under the origin
};

/// Which of the command line's options were given explicitly (they override the scenario file's values).
struct SimulateGiven {
  bool duration = false, seed = false, params = false, overrides = false, altitude = false, terrain = false,
       terrain_backend = false;
};

/// Runs the command; returns the exit status (0, 1 when the flight diverged). Throws InputError on bad input.
int simulate_command(SimulateOptions options, VehicleOptions vehicle, const SimulateGiven& given, std::ostream& out);

}  // namespace helisim::cli
