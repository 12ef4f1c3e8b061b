#pragma once
// Which run `omnidist train --resume` continues, and with which config.
//
//   train --resume RUN_DIR            exactly that run (or RUN_DIR/last.ckpt), from its
//                                     saved config.yaml: epochs, image size and the rest
//                                     need not be repeated
//   train --config EXP.yaml --resume  the newest unfinished run of that experiment's
//                                     <project>/<name> (name, name2, name3, ...); a finished
//                                     run is resumed only when named, with more train.epochs
//
// Command-line overrides may change the keys a resumed run may change
// (resumable_keys(): train.epochs to extend it, threads, workers, patience,
// the process count); any other difference from the saved config is an
// error naming the key, both values and the folder.
#include <string>
#include <vector>

#include "omnidist/core/config.hpp"

namespace omnidist::engine {

/// Keys (and key prefixes) whose value may differ from the saved run on --resume.
const std::vector<std::string>& resumable_keys();

/// How far a run folder got: "finished" (all epochs, or stopped early on
/// patience), "interrupted", "running" or "failed" (status.json, written by the
/// trainer); "unknown" for a folder without one.
std::string run_status(const std::string& run_dir);
/// The trainer's status.json: {"status", "epoch" (done), "epochs"}.
void write_run_status(const std::string& run_dir, const std::string& status, int epochs_done, int epochs);

struct ResumePlan {
  std::string run_dir;
  Config cfg;  ///< the run's saved config ⊕ the command line's resumable overrides
};

/// `--resume RUN_DIR` (a run folder or its last.ckpt).
ResumePlan plan_resume_at(const std::string& where, const std::vector<std::string>& overrides);
/// `--resume` without a folder: the newest unfinished run named by `requested`
/// (project / name); `requested` must agree with that run's saved config
/// outside resumable_keys().
ResumePlan plan_resume_latest(const Config& requested, const std::vector<std::string>& overrides);

/// `--resume` on a folder without last.ckpt: what happened and what to do
/// (start from its best.ckpt with model.weights=, or start the run again).
std::string no_checkpoint_message(const std::string& run_dir);

/// Error text for config differences: "key: saved 640, now 320 (in runs/x/config.yaml)" per key.
std::string describe_config_difference(const Config& saved, const Config& live, const std::vector<std::string>& keys,
                                       const std::string& folder);

}  // namespace omnidist::engine
