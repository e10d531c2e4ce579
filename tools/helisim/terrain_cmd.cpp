#include "terrain_cmd.hpp"

#include <cmath>
#include <iomanip>

#include "helisim/terrain/ranging.hpp"
#include "helisim/terrain_io/terrain_io.hpp"

namespace helisim::cli {

using nlohmann::json;

CLI::App* add_range_command(CLI::App& app, RangeOptions& o) {
  auto* cmd = app.add_subcommand("range", "height above terrain and the 8 ultrasonic channels at one pose (no noise)");
  cmd->add_option("--terrain", o.terrain, "builtin:flat|slope|hills|steps[:key=value,...], FILE.obj|.stl|.csv|.bt|.ot");
  cmd->add_option("--position", o.position_ned_m, "CG position N,E,D [m]")->delimiter(',')->expected(3);
  cmd->add_option("--attitude", o.attitude_rad, "Euler angles PHI,THETA,PSI [rad]")->delimiter(',')->expected(3);
  cmd->add_option("--backend", o.backend, "embree (default) or octomap")->check(CLI::IsMember({"embree", "octomap"}));
  cmd->add_option("--resolution", o.resolution_m, "voxel size of a mesh converted for octomap [m]")
      ->check(CLI::Range(0.01, 10.0));
  cmd->add_flag("--json", o.json, "machine-readable output");
  return cmd;
}

int run_range_command(const RangeOptions& o, std::ostream& out, std::ostream& err) {
  try {
    for (double v : o.position_ned_m)
      if (!std::isfinite(v)) throw terrain::TerrainInputError("--position: values must be finite");
    for (double v : o.attitude_rad)
      if (!std::isfinite(v)) throw terrain::TerrainInputError("--attitude: values must be finite");
    const auto t = terrain::load_terrain(o.terrain, terrain::parse_backend(o.backend), o.resolution_m);
    const terrain::RangingModel model = terrain::build_ranging_model(terrain::default_ranging_config());
    const Eigen::Vector3d cg(o.position_ned_m[0], o.position_ned_m[1], o.position_ned_m[2]);
    const Eigen::Matrix3d c = terrain::ned_from_body_euler(o.attitude_rad[0], o.attitude_rad[1], o.attitude_rad[2]);
    const terrain::HeightReading h = terrain::height_above_terrain(*t, cg, model.config.height_max_range_m);
    json j;
    j["h_agl"] = h.valid ? json(h.height_m) : json(nullptr);
    j["h_agl_valid"] = h.valid;
    j["backend"] = t->backend();
    j["channels"] = json::array();
    for (int i = 0; i < terrain::kRangingChannels; ++i) {
      const terrain::ChannelReading r = terrain::channel_true_range(model, i, *t, cg, c);
      j["channels"].push_back({{"name", model.config.channels[i].name},
                               {"range_m", r.valid ? json(r.range_m) : json(nullptr)},
                               {"valid", r.valid}});
    }
    if (o.json) {
      out << j.dump(2) << "\n";
    } else {
      out << std::setprecision(4) << "terrain " << o.terrain << " (" << t->backend() << "): height above terrain "
          << (h.valid ? std::to_string(h.height_m) + " m" : std::string("invalid")) << "\n";
      for (const auto& ch : j["channels"])
        out << "  " << std::setw(10) << ch["name"].get<std::string>() << "  "
            << (ch["valid"].get<bool>() ? std::to_string(ch["range_m"].get<double>()) + " m" : std::string("no echo"))
            << "\n";
    }
    return 0;
  } catch (const terrain::TerrainInputError& e) {
    err << "helisim range: " << e.what() << "\n";
    return 2;
  }
}

}  // namespace helisim::cli
