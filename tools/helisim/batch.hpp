#pragma once
// `helisim batch PLAN.toml`: the runs of a plan (libs/batch) as `helisim run --lockstep` child processes, --jobs at a
// time, each dataset written under a temporary name and renamed when complete, with the resolved scenario embedded;
// the manifest (manifest.csv, manifest.h5) rewritten after every run. `helisim batch merge DIR`: the manifest of all
// shards. docs/datasets.md has the layout and the schema.
#include <ostream>
#include <string>

namespace helisim::cli {

struct BatchOptions {
  std::string plan;
  int jobs = 1;
  std::string out;       ///< the batch's directory; default out/batch-<plan name>
  bool resume = false;   ///< skip runs whose dataset is complete with the same configuration hash
  std::string executor;  ///< passed to `helisim run --executor` when given; empty: run's default
  std::string compression = "1";  ///< passed to `helisim run --compression`; part of each run's hash unless "1"
  std::string shard;     ///< "I/N": the runs whose index is I modulo N (0 <= I < N)
  int progress = -1;     ///< 1: progress bar, 0: JSON lines, -1: a bar when stdout is a terminal
};

/// Exit status: 0 every run complete; 1 a run failed or the batch was interrupted; 2 bad input (before any run);
/// 3 the disk filled up (the batch stopped, its manifest consistent).
int batch_command(const BatchOptions& options, std::ostream& out, std::ostream& err);

/// Builds DIR/manifest.{csv,h5} from DIR/batch.json and the runs in DIR/runs (every shard's).
int batch_merge_command(const std::string& dir, std::ostream& out, std::ostream& err);

}  // namespace helisim::cli
