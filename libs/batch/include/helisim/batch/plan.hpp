#pragma once
/// @file plan.hpp
/// Batch plans for `helisim batch` (docs/datasets.md): a base scenario and parameter file, fixed settings, and sweeps
/// over scenario keys ("initial.altitude_m", "wind.speed_20ft_m_s") and parameter keys ("params.WT",
/// "params.actuators.b1.delay_s"), expanded into runs, each a resolved scenario file and its hash. No file I/O: the
/// caller reads the plan and the base scenario and writes the runs.
///
///     [base]    scenario = "../scenarios/x.toml" (relative to the plan), params = "r50"
///     [set]     "run.duration_s" = 60, "params.actuators.enabled" = true
///     [[sweep]] key = "...", and one of
///               grid = [from, to, count]   count values from..to, evenly spaced (count 1: from)
///               list = [v1, v2, ...]       numbers, booleans or strings
///               uniform = [lo, hi]         x = lo + (hi - lo) u
///               normal = [mean, sd]        x = mean + sd n
///               lhs = [lo, hi]             Latin hypercube (McKay, Beckman & Conover 1979): for run j of R,
///                                          x = lo + (hi - lo) (pi(j) + u) / R with pi a random permutation per key
///     [random]  runs = R, seed = S, run_seeds = false (true: each draw gets its own run.seed)
///
/// Grid and list sweeps form a Cartesian product (the first sweep varies slowest); the R random draws vary fastest
/// within each of its points. The uniforms u and normals n come from helisim::random::NormalRng seeded per key with
/// stream_seed(S, key's index among the random sweeps), so a plan gives the same runs on every platform.
#include <cstdint>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace helisim::batch {

/// A plan that cannot be run: "file:line: key: reason".
struct PlanError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A swept or set value as the plan gave it.
using Value = std::variant<double, bool, std::string>;

/// The value as TOML / the override syntax writes it: numbers with 17 significant digits, booleans true/false.
std::string to_text(const Value& v);

enum class SweepKind { grid, list, uniform, normal, lhs };

struct Sweep {
  std::string key;
  SweepKind kind = SweepKind::list;
  std::vector<Value> values;  ///< grid and list: the values
  double a = 0.0, b = 0.0;    ///< uniform, lhs: [lo, hi]; normal: mean, sd
  int line = 0;
  bool random() const { return kind == SweepKind::uniform || kind == SweepKind::normal || kind == SweepKind::lhs; }
};

/// The keys a plan may name: the scenario's ("table.key"), and the parameter file's ("params." + Appendix A name or
/// table key; "wind." + a [wind] key is a scenario key).
struct KeyCatalog {
  std::set<std::string> scenario_keys;
  std::set<std::string> parameter_keys;
};

struct Plan {
  std::string source;     ///< the plan's file name, for messages
  std::string scenario;   ///< the base scenario file, relative to the plan as given; empty: none (the defaults)
  std::string params;     ///< parameter file or preset; empty: the scenario's
  std::vector<std::pair<std::string, Value>> set;
  std::vector<Sweep> sweeps;
  int random_runs = 0;
  std::uint64_t random_seed = 0;
  bool run_seeds = false;
};

/// The most runs one plan may make (each sweep and [random] runs are bounded by it too).
inline constexpr double kMaxRuns = 1e6;

/// Parses and checks a plan: unknown tables and keys, empty sweeps, bad distributions and non-finite bounds are
/// PlanError with the plan's line; a plan of more than kMaxRuns runs is a PlanError too.
Plan parse_plan(std::string_view text, const std::string& source, const KeyCatalog& keys);

/// One run of a plan.
struct RunSpec {
  int index = 0;
  std::string id;                                        ///< "run-0007" (at least 4 digits)
  std::vector<std::pair<std::string, Value>> swept;      ///< in the plan's sweep order
  long seed = 1;                                         ///< the run's run.seed
  std::string config;                                    ///< the resolved scenario, TOML
  std::string hash;  ///< 16 hex digits: FNV-1a 64 of config, executor and (when not gzip 1) compression
};

/// Expands `plan` over `base_scenario` (its text; `base_dir` is its directory, for its relative [services] config).
/// Parameter keys go into [aircraft] set after the base's overrides; scenario keys replace the base's. Throws
/// PlanError when the base scenario is not valid TOML. `compression` (`helisim run --compression`) is part of the
/// hash, except the default "1", so that a batch made before the option existed resumes as it was.
std::vector<RunSpec> expand(const Plan& plan, std::string_view base_scenario, const std::string& base_source,
                            const std::string& base_dir, const std::string& executor,
                            const std::string& compression = "1");

/// The runs of shard `shard` of `shards` (0-based): every run whose index is shard modulo shards.
std::vector<RunSpec> shard_of(const std::vector<RunSpec>& runs, int shard, int shards);

/// FNV-1a 64 (Fowler, Noll, Vo) of `text`, as 16 lower-case hex digits.
std::string fnv1a64_hex(std::string_view text);

}  // namespace helisim::batch
