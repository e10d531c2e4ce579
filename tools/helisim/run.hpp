#pragma once
// `helisim run`: the distributed simulation, one process per service.
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <stdexcept>
#include <string>
#include <vector>

namespace helisim::cli {

struct RunOptions {
  std::string scenario = "builtin:default";
  double duration_s = 30.0;
  bool realtime = false;  ///< default lockstep: deterministic, as fast as the machine allows
  long seed = 1;
  std::string out;        ///< dataset path; default out/helisim-run.h5 (never overwritten: .1, .2, ... appended)
  std::string compression = "1";  ///< the dataset's tables: "0" uncompressed, "1"-"9" gzip level, "lz4"
  bool json = false;
  std::vector<std::string> without;  ///< roles left to an outside DDS participant, which lockstep waits for
  std::vector<std::string> omit;     ///< roles nobody plays: not started, not waited for (the controller's: the safe command)
  std::string params = "r50";
  std::vector<std::string> overrides;
  std::string wind_from;  ///< the scenario file when it has a [wind] table (it replaces the parameter file's)
  int domain = -1;        ///< DDS domain; default the lowest from kDefaultDomain no other run on this machine holds
  double altitude_m = 10.0;          ///< initial hover height
  std::vector<std::string> inputs;   ///< scripted inputs on top of the controller (scenario files)
  bool inputs_set = false;           ///< a scenario file gave the inputs (else the built-in scenario's)
  bool shared_memory = false;        ///< iceoryx shared memory between the local services (starts iox-roudi)
  std::string config;                ///< Cyclone DDS XML every service starts with (--config); empty: the built-in one
  /// `helisim lab keys` directory: each service joins with its own identity and permissions (DDS Security,
  /// docs/security.md); empty: no security.
  std::string security;
  /// Restarts allowed per service that dies mid-run (not the dynamics, which is the clock); -1: 3 in real time, 0 in
  /// lockstep (a restarted service's state differs, so a lockstep run fails loudly instead).
  int restarts = -1;
  double restart_delay_s = 0.2;  ///< pause before a restart (a crash loop does not spin)
  /// Command prefix per service, i.e. where it runs: {"controller": ["ip", "netns", "exec", "lab-b"]} or ssh.
  std::map<std::string, std::vector<std::string>> launch;
  double descend_to_m = -1.0;        ///< >= 0: the controller descends (or climbs) to this height after the start
  double descent_rate_m_s = 0.5;
  double descent_start_s = 2.0;
  std::string terrain = "builtin:flat";     ///< terrain spec for helisim-terrain (docs/terrain.md)
  std::string terrain_backend = "embree";   ///< embree or octomap
  /// Controller service law: hover, nn, inversion, open-loop (the plant's trim plus the scripted inputs); empty: the
  /// scenario's (hover).
  std::string controller;
  /// Real time: run helisim-stall-probe beside the services and split the deadline misses by cause
  /// (libs/realtime/stalls.hpp): the platform's stalls, or helisim's own.
  /// Off by default: its 1 kHz timer on every vCPU perturbs what it measures (frame-start jitter p99 0.07-0.74 ms
  /// without it, 1.8-2.1 ms with it, in alternating 90 s runs on this VM).
  bool stall_probe = false;
  /// [controller] waypoints: "north,east,altitude,heading;..." [m, m, m above the start's ground, rad] for the nn /
  /// inversion law's waypoint sequencing; empty: none.
  std::string waypoints;
  double waypoint_radius_m = 0.5;   ///< acceptance radius [m]
  double waypoint_hold_s = 2.0;     ///< time to stay inside it [s]
  /// The keys a scenario file gave ("table.key", or "wind" for its [wind] table), with their lines: what a command
  /// that cannot fly one refuses by name.
  std::map<std::string, int> scenario_keys;
  double join_timeout_s = 20.0;     ///< start-up: the longest the dynamics waits for every role to join [s]
  double frame_timeout_s = 2.0;     ///< lockstep: the longest a frame waits for its answers [s]
  /// dds: one process per service over DDS; fused: the five roles' cores in this process, no DDS (fused.hpp).
  std::string executor = "dds";
  /// HOST:PORT of FlightGear's native-FDM input: helisim-viewer sends it the truth (docs/flightgear.md); empty: none.
  std::string flightgear;
  double flightgear_rate_hz = 0.0;  ///< packets per second of simulated time (30-60); 0: 50 with --flightgear
  /// The NED origin on the earth for the view: latitude, longitude [deg], ground altitude above sea level [m];
  /// empty: 35, 139, 0 with --flightgear.
  std::vector<double> origin;
  /// A pilot in the loop (docs/pilot.md): helisim-pilot reads this evdev device, FIFO or recording of struct
  /// input_event; empty: none. Real time only.
  std::string pilot;
  std::string pilot_map;  ///< its mapping file; empty with --pilot: deploy/pilot/transmitter.toml
};

/// The DDS domain of a run on a machine where no other helisim run holds it; the next free one otherwise.
inline constexpr int kDefaultDomain = 1;
inline constexpr int kMaxDomain = 230;
/// An outside role that left more than this share of the frames unanswered fails the run (`ok` false).
inline constexpr double kMaxUnansweredShare = 0.01;

/// Bad options: exit status 2.
struct RunInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The options as run_command checks them before any process starts (built-in scenarios, roles, terrain, the
/// vehicle); throws RunInputError.
RunOptions check_run_options(const RunOptions& options);

/// Runs the scenario; returns 0 when every service finished cleanly.
int run_command(const RunOptions& options, std::ostream& out, std::ostream& err);

}  // namespace helisim::cli
