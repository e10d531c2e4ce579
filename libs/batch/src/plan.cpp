#include "helisim/batch/plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <numeric>
#include <sstream>
#include <toml++/toml.h>

#include "helisim/parameter_file/parameter_file.hpp"

#include "helisim/random/normal.hpp"

namespace helisim::batch {

namespace {

[[noreturn]] void fail(const std::string& source, const toml::node* node, const std::string& key,
                       const std::string& reason) {
  throw PlanError(ParameterError{source, node ? static_cast<int>(node->source().begin.line) : 0, key, reason}.message());
}

double finite_number(const std::string& source, const toml::node& node, const std::string& key) {
  double x = 0.0;
  if (const auto* f = node.as_floating_point()) x = f->get();
  else if (const auto* i = node.as_integer()) x = static_cast<double>(i->get());
  else fail(source, &node, key, "must be a number");
  if (!std::isfinite(x)) fail(source, &node, key, "not finite");
  return x;
}

Value value_of(const std::string& source, const toml::node& node, const std::string& key) {
  if (node.is_number()) return finite_number(source, node, key);
  if (const auto* b = node.as_boolean()) return b->get();
  if (const auto* s = node.as_string()) return s->get();
  fail(source, &node, key, "must be a number, a boolean or a string");
}

std::string text_of(const std::string& source, const toml::node& node, const std::string& key) {
  if (const auto* s = node.as_string()) return s->get();
  fail(source, &node, key, "must be a string");
}

/// [a, b] from an array of two finite numbers.
std::pair<double, double> pair_of(const std::string& source, const toml::node& node, const std::string& key) {
  const auto* a = node.as_array();
  if (!a || a->size() != 2) fail(source, &node, key, "must be an array of two numbers");
  return {finite_number(source, *a->get(0), key), finite_number(source, *a->get(1), key)};
}

void check_key(const std::string& source, const toml::node& node, const std::string& key, const KeyCatalog& keys) {
  if (key.rfind("params.", 0) == 0) {
    if (!keys.parameter_keys.count(key.substr(7)))
      fail(source, &node, key, "unknown parameter key (helisim params --keys; Appendix A names)");
  } else if (!keys.scenario_keys.count(key)) {
    fail(source, &node, key, "unknown key (a scenario key such as initial.altitude_m, or params.NAME)");
  }
}

std::string number_text(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

/// The scenario key "table.key" (or "wind.a.b") set to `v` in `root`.
void assign(toml::table& root, const std::string& key, const Value& v) {
  std::vector<std::string> parts;
  std::size_t from = 0;
  for (std::size_t dot; (dot = key.find('.', from)) != std::string::npos; from = dot + 1)
    parts.push_back(key.substr(from, dot - from));
  parts.push_back(key.substr(from));
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    auto* next = (*t)[parts[i]].as_table();
    if (!next) {
      t->insert_or_assign(parts[i], toml::table{});
      next = (*t)[parts[i]].as_table();
    }
    t = next;
  }
  const std::string& leaf = parts.back();
  std::visit(
      [&](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, double>) {
          // Integral values are written as TOML integers, so that integer keys (run.seed) stay integers.
          if (std::floor(x) == x && std::abs(x) < 9e15) t->insert_or_assign(leaf, static_cast<std::int64_t>(x));
          else t->insert_or_assign(leaf, x);
        } else {
          t->insert_or_assign(leaf, x);
        }
      },
      v);
}

void add_override(toml::table& root, const std::string& name, const Value& v) {
  auto* aircraft = root["aircraft"].as_table();
  if (!aircraft) {
    root.insert_or_assign("aircraft", toml::table{});
    aircraft = root["aircraft"].as_table();
  }
  auto* set = (*aircraft)["set"].as_array();
  if (!set) {
    aircraft->insert_or_assign("set", toml::array{});
    set = (*aircraft)["set"].as_array();
  }
  set->push_back(name + "=" + to_text(v));
}

void apply(toml::table& root, const std::string& key, const Value& v) {
  if (key.rfind("params.", 0) == 0) add_override(root, key.substr(7), v);
  else assign(root, key, v);
}

bool is_absolute(const std::string& p) { return !p.empty() && p.front() == '/'; }

std::string join(const std::string& dir, const std::string& p) {
  if (dir.empty() || is_absolute(p)) return p;
  return dir.back() == '/' ? dir + p : dir + "/" + p;
}

toml::table parse_toml(std::string_view text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw PlanError(ParameterError{source, static_cast<int>(e.source().begin.line), "",
                                   "not valid TOML: " + std::string(e.description())}.message());
  }
}

}  // namespace

std::string to_text(const Value& v) {
  if (const auto* d = std::get_if<double>(&v)) return number_text(*d);
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  return std::get<std::string>(v);
}

std::string fnv1a64_hex(std::string_view text) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

Plan parse_plan(std::string_view text, const std::string& source, const KeyCatalog& keys) {
  const toml::table root = parse_toml(text, source);
  Plan plan;
  plan.source = source;
  bool have_random = false;
  const toml::node* random_node = nullptr;
  for (const auto& [k, node] : root) {
    const std::string name(k.str());
    if (name == "base") {
      if (!node.is_table()) fail(source, &node, name, "must be a table");
      for (const auto& [bk, bn] : *node.as_table()) {
        const std::string key = "base." + std::string(bk.str());
        if (bk.str() == "scenario") plan.scenario = text_of(source, bn, key);
        else if (bk.str() == "params") plan.params = text_of(source, bn, key);
        else fail(source, &bn, key, "unknown key (scenario, params)");
      }
    } else if (name == "set") {
      if (!node.is_table()) fail(source, &node, name, "must be a table of \"key\" = value");
      for (const auto& [sk, sn] : *node.as_table()) {
        const std::string key(sk.str());
        if (sn.is_table()) fail(source, &sn, key, "write the whole key in quotes: \"table.key\" = value");
        check_key(source, sn, key, keys);
        plan.set.emplace_back(key, value_of(source, sn, key));
      }
    } else if (name == "random") {
      if (!node.is_table()) fail(source, &node, name, "must be a table");
      have_random = true;
      random_node = &node;
      bool runs_given = false;
      for (const auto& [rk, rn] : *node.as_table()) {
        const std::string key = "random." + std::string(rk.str());
        if (rk.str() == "runs") {
          const double n = finite_number(source, rn, key);
          if (n < 1 || n > 1e6 || n != std::floor(n)) fail(source, &rn, key, "must be an integer in [1, 1000000]");
          plan.random_runs = static_cast<int>(n);
          runs_given = true;
        } else if (rk.str() == "seed") {
          const auto* i = rn.as_integer();
          if (!i || i->get() < 0) fail(source, &rn, key, "must be a non-negative integer");
          plan.random_seed = static_cast<std::uint64_t>(i->get());
        } else if (rk.str() == "run_seeds") {
          const auto* b = rn.as_boolean();
          if (!b) fail(source, &rn, key, "must be true or false");
          plan.run_seeds = b->get();
        } else {
          fail(source, &rn, key, "unknown key (runs, seed, run_seeds)");
        }
      }
      if (!runs_given) fail(source, &node, "random.runs", "missing: the number of random draws");
    } else if (name == "sweep") {
      const auto* list = node.as_array();
      if (!list || !list->is_array_of_tables()) fail(source, &node, name, "must be [[sweep]] tables");
      for (const auto& item : *list) {
        const auto& t = *item.as_table();
        Sweep s;
        s.line = static_cast<int>(item.source().begin.line);
        const toml::node* key_node = t.get("key");
        if (!key_node) fail(source, &item, "sweep.key", "missing");
        s.key = text_of(source, *key_node, "sweep.key");
        check_key(source, *key_node, s.key, keys);
        int kinds = 0;
        for (const auto& [sk, sn] : t) {
          const std::string field(sk.str()), key = s.key + "." + field;
          if (field == "key") continue;
          ++kinds;
          if (kinds > 1) fail(source, &sn, s.key, "give one of grid, list, uniform, normal, lhs");
          if (field == "grid") {
            const auto* a = sn.as_array();
            if (!a || a->size() != 3) fail(source, &sn, s.key, "grid must be [from, to, count]");
            const double from = finite_number(source, *a->get(0), s.key), to = finite_number(source, *a->get(1), s.key),
                         count = finite_number(source, *a->get(2), s.key);
            if (count != std::floor(count) || count < 0 || count > 1e6)
              fail(source, &sn, s.key, "grid count must be an integer in [1, 1000000]");
            if (count == 0) fail(source, &sn, s.key, "empty sweep (grid count 0)");
            if (count == 1 && from != to) fail(source, &sn, s.key, "grid of 1 value needs from == to");
            s.kind = SweepKind::grid;
            const int n = static_cast<int>(count);
            for (int i = 0; i < n; ++i) {
              const double x = n == 1 ? from : from + (to - from) * i / (n - 1);
              s.values.emplace_back(std::in_place_type<double>, x);
            }
          } else if (field == "list") {
            const auto* a = sn.as_array();
            if (!a) fail(source, &sn, s.key, "list must be an array");
            if (a->empty()) fail(source, &sn, s.key, "empty sweep (list [])");
            s.kind = SweepKind::list;
            for (const auto& v : *a) s.values.push_back(value_of(source, v, s.key));
          } else if (field == "uniform" || field == "lhs") {
            std::tie(s.a, s.b) = pair_of(source, sn, s.key);
            if (!(s.a < s.b)) fail(source, &sn, s.key, field + " needs lo < hi");
            s.kind = field == "uniform" ? SweepKind::uniform : SweepKind::lhs;
          } else if (field == "normal") {
            std::tie(s.a, s.b) = pair_of(source, sn, s.key);
            if (!(s.b > 0.0)) fail(source, &sn, s.key, "normal needs [mean, sd] with sd > 0");
            s.kind = SweepKind::normal;
          } else {
            fail(source, &sn, key, "unknown distribution (grid, list, uniform, normal, lhs)");
          }
        }
        if (kinds == 0) fail(source, &item, s.key, "no values: give one of grid, list, uniform, normal, lhs");
        for (const auto& other : plan.sweeps)
          if (other.key == s.key) fail(source, key_node, s.key, "swept twice");
        for (const auto& [k2, v2] : plan.set)
          if (k2 == s.key) fail(source, key_node, s.key, "both set in [set] and swept");
        plan.sweeps.push_back(std::move(s));
      }
    } else {
      fail(source, &node, name, "unknown table (base, set, sweep, random)");
    }
  }
  const bool any_random = std::any_of(plan.sweeps.begin(), plan.sweeps.end(), [](const Sweep& s) { return s.random(); });
  if (any_random && !have_random) {
    const auto& s = *std::find_if(plan.sweeps.begin(), plan.sweeps.end(), [](const Sweep& x) { return x.random(); });
    std::ostringstream m;
    m << source << ":" << s.line << ": " << s.key << ": a random sweep needs [random] runs and seed";
    throw PlanError(m.str());
  }
  if (have_random && !any_random && !plan.run_seeds)
    fail(source, random_node, "random", "no random sweep (uniform, normal, lhs) and run_seeds false: nothing to draw");
  if (!have_random) plan.random_runs = 1;
  // The runs are the product of the grid and list sweeps' sizes times the random draws: bounded like each factor,
  // so that a plan of several large sweeps is refused instead of exhausting memory in expand().
  double total = plan.random_runs;
  for (const auto& s : plan.sweeps)
    if (!s.random()) total *= static_cast<double>(s.values.size());
  if (total > kMaxRuns) {
    std::ostringstream m;
    m << std::fixed << std::setprecision(0) << source << ": the plan makes " << total
      << " runs (its sweeps' sizes times [random] runs): at most " << kMaxRuns;
    throw PlanError(m.str());
  }
  return plan;
}

std::vector<RunSpec> expand(const Plan& plan, std::string_view base_scenario, const std::string& base_source,
                            const std::string& base_dir, const std::string& executor,
                            const std::string& compression) {
  toml::table base = parse_toml(base_scenario, base_source);
  // The base's relative [services] config is relative to its file: made absolute, the run's file can live anywhere.
  if (auto* services = base["services"].as_table())
    if (auto* config = (*services)["config"].as_string()) *config = join(base_dir, config->get());
  if (!plan.params.empty()) assign(base, "aircraft.params", plan.params);
  for (const auto& [k, v] : plan.set) apply(base, k, v);

  std::vector<const Sweep*> product, random;
  for (const auto& s : plan.sweeps) (s.random() ? random : product).push_back(&s);
  const int draws = plan.random_runs;
  // The random design: draws x random sweeps, each key from its own stream.
  std::vector<std::vector<double>> design(random.size(), std::vector<double>(draws));
  for (std::size_t d = 0; d < random.size(); ++d) {
    helisim::random::NormalRng rng(helisim::random::stream_seed(plan.random_seed, d));
    const Sweep& s = *random[d];
    if (s.kind == SweepKind::lhs) {
      std::vector<int> perm(draws);
      std::iota(perm.begin(), perm.end(), 0);
      for (int i = draws - 1; i > 0; --i) {  // Fisher-Yates
        const int j = static_cast<int>(rng.uniform() * (i + 1));
        std::swap(perm[i], perm[std::min(j, i)]);
      }
      for (int j = 0; j < draws; ++j) design[d][j] = s.a + (s.b - s.a) * (perm[j] + rng.uniform()) / draws;
    } else {
      for (int j = 0; j < draws; ++j)
        design[d][j] = s.kind == SweepKind::uniform ? s.a + (s.b - s.a) * rng.uniform() : s.a + s.b * rng.normal();
    }
  }
  helisim::random::NormalRng seeds(helisim::random::stream_seed(plan.random_seed, 1u << 20));
  std::vector<long> run_seed(draws);
  for (auto& x : run_seed) x = static_cast<long>(helisim::random::splitmix64(seeds.uniform() * 0x1.0p53) >> 33);

  std::size_t points = 1;
  for (const Sweep* s : product) points *= s->values.size();
  const std::size_t total = points * draws;
  const int width = std::max<int>(4, static_cast<int>(std::to_string(total > 0 ? total - 1 : 0).size()));
  std::vector<RunSpec> runs;
  runs.reserve(total);
  for (std::size_t p = 0; p < points; ++p) {
    std::vector<std::size_t> at(product.size());
    std::size_t rest = p;
    for (std::size_t i = product.size(); i-- > 0;) {
      at[i] = rest % product[i]->values.size();
      rest /= product[i]->values.size();
    }
    for (int j = 0; j < draws; ++j) {
      RunSpec r;
      r.index = static_cast<int>(runs.size());
      char id[32];
      std::snprintf(id, sizeof id, "run-%0*d", width, r.index);
      r.id = id;
      toml::table config = base;
      std::size_t pi = 0, ri = 0;
      for (const auto& s : plan.sweeps) {
        const Value v = s.random() ? Value(design[ri++][j]) : s.values[at[pi++]];
        apply(config, s.key, v);
        r.swept.emplace_back(s.key, v);
      }
      if (plan.run_seeds) assign(config, "run.seed", static_cast<double>(run_seed[j]));
      if (const auto* run = config["run"].as_table())
        if (const auto* seed = (*run)["seed"].as_integer()) r.seed = static_cast<long>(seed->get());
      std::ostringstream text;
      text << "# " << r.id << " of " << plan.source << "\n" << toml::toml_formatter(config) << "\n";
      r.config = text.str();
      // The id line is not hashed: the same configuration has the same hash wherever it sits in a plan.
      std::ostringstream hashed;
      hashed << toml::toml_formatter(config) << "\nexecutor = " << (executor.empty() ? "dds" : executor) << "\n";
      if (compression != "1") hashed << "compression = " << compression << "\n";
      r.hash = fnv1a64_hex(hashed.str());
      runs.push_back(std::move(r));
    }
  }
  return runs;
}

std::vector<RunSpec> shard_of(const std::vector<RunSpec>& runs, int shard, int shards) {
  std::vector<RunSpec> out;
  for (const auto& r : runs)
    if (r.index % shards == shard) out.push_back(r);
  return out;
}

}  // namespace helisim::batch
