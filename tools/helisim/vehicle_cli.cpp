#include "vehicle_cli.hpp"

#include "helisim/config_io/config_io.hpp"
#include "helisim/terrain_io/terrain_io.hpp"

namespace helisim::cli {

void add_vehicle_options(CLI::App* app, VehicleOptions& o) {
  app->add_option("--params", o.params, "parameter file or preset (r50, r50-avionics, r50-appendix-a, r50-flight)");
  app->add_option("--set", o.overrides,
                  "override NAME=VALUE (Appendix A name, its units) or table.key=VALUE (e.g. actuators.b1.delay_s=0.1)");
  app->add_flag("--json", o.json, "machine-readable output");
  app->add_option("--units", o.units, "si (default) or english (ft, ft/s: the thesis's units)")
      ->check(CLI::IsMember({"si", "english"}));
  app->add_flag("--no-control-rotor", o.no_control_rotor, "k_MR = 1, k_beta = 0, control-rotor states dropped");
  app->add_option("--flapping", o.flapping, "quasi-steady (8-DOF) or first-order (10-DOF); default: [model]")
      ->check(CLI::IsMember({"quasi-steady", "first-order"}));
  app->add_option("--plot", o.plot, "write a plot (PNG or SVG) with matplotlib");
  app->add_flag("--bare", o.bare,
                "the thesis's bare airframe: no actuators, still air, no ground effect (the tables of Ch. 5)");
  app->add_option("--terrain", o.terrain, "terrain under the helicopter for the ground effect (default builtin:flat)");
  app->add_option("--terrain-backend", o.terrain_backend, "embree (default) or octomap")
      ->check(CLI::IsMember({"embree", "octomap"}));
}

VehicleConfig load_config(const VehicleOptions& o, const std::string& wind_from, double dt_s) {
  VehicleConfig c = config_io::load_vehicle({o.params, wind_from, o.overrides, dt_s});
  if (o.no_control_rotor) c.sections.model.control_rotor = false;
  if (!o.flapping.empty())
    c.sections.model.flapping = o.flapping == "first-order" ? FlappingModel::kFirstOrder : FlappingModel::kQuasiSteady;
  return c;
}

LoadedPlant load_plant(const VehicleOptions& o, const VehicleConfig& config, double dt_s) {
  LoadedPlant p;
  try {
    p.terrain = terrain::load_terrain(o.terrain, terrain::parse_backend(o.terrain_backend));
  } catch (const terrain::TerrainInputError& e) {
    throw InputError(std::string("--terrain: ") + e.what());
  }
  p.model = plant::build_plant(config, dt_s, p.terrain.get(), o.bare);
  return p;
}

}  // namespace helisim::cli
