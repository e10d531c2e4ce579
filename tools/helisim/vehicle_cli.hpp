#pragma once
// The vehicle options every analysis command takes (--params, --set, --bare, --terrain, the model flags), and the
// plant they build: the one loader (libs/config_io) and the one plant (libs/plant).
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "helisim/plant/plant.hpp"
#include "helisim/terrain/terrain.hpp"

namespace helisim::cli {

struct VehicleOptions {
  std::string params = "r50";
  std::vector<std::string> overrides;
  bool json = false;
  std::string units = "si";
  bool no_control_rotor = false;
  std::string flapping;  ///< empty: the parameter file's [model] flapping
  std::string plot;
  bool bare = false;     ///< the thesis's bare airframe: actuators pass through, still air, no ground effect
  std::string terrain = "builtin:flat";
  std::string terrain_backend = "embree";
};

void add_vehicle_options(CLI::App* app, VehicleOptions& o);

/// The configuration: the parameter file (or preset), a scenario's [wind] (`wind_from`), the overrides, then the
/// model flags given on the command line over its [model] table. Throws InputError.
VehicleConfig load_config(const VehicleOptions& o, const std::string& wind_from = "", double dt_s = 0.01);

/// A plant and the terrain it flies over (the terrain outlives the plant that points to it).
struct LoadedPlant {
  std::unique_ptr<terrain::Terrain> terrain;
  plant::PlantModel model;
};
/// Loads the terrain (InputError on a bad spec) and builds the plant over it.
LoadedPlant load_plant(const VehicleOptions& o, const VehicleConfig& config, double dt_s = 0.01);

/// The run id of a seed, as `helisim run` gives it to its services: 1000003 seed + 17.
inline unsigned long long run_id_of_seed(long seed) { return 1000003ULL * static_cast<unsigned long long>(seed) + 17ULL; }

}  // namespace helisim::cli
