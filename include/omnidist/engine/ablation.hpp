#pragma once
// `omnidist ablate`: the paper's whole experiment from one file
// (configs/ablations/<preset>.yaml, keys under `ablation:`; docs/reproducing.md).
// For the dataset it names (generated with the synth preset when missing, and
// its equirectangular twin when a variant needs one) it trains every variant
// that is not finished (best.ckpt + train.done; a run with last.ckpt and no
// marker is resumed), evaluates every model on the test split at each
// principal-point shift, scores the baselines with their distance estimator
// on the boxes of a named variant, groups by condition where the split has
// several, times inference at speed.imgsz, tracks the `tracking` sequences
// with every fisheye variant (docs/tracking.md), and writes the manifest
// <out>/ablation.json that `omnidist report` reads. One folder per
// variant/baseline holds config.yaml (resolved), metrics.json,
// shift_<px>/metrics.json and speed.json. Existing metrics files are kept
// (the runner is resumable at every step); `reeval` redoes them.
//
//   auto plan = AblationPlan::from_config(Config::load("configs/ablations/synth-loaf.yaml"));
//   AblationOutcome res = run_ablation(plan, {});
#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "omnidist/core/config.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/eval/distance_estimator.hpp"

namespace omnidist::engine {

struct AblationVariant {
  std::string name;    ///< display name (Y7-D)
  std::string folder;  ///< run folder under `out` (y7-d)
  std::string config;  ///< experiment file
  std::vector<std::string> overrides;
  bool equirect = false;  ///< trained and evaluated on the equirectangular twin
};

struct AblationBaseline {
  std::string name, folder;
  std::string estimator;  ///< geometric | depth-model: the name of `source`, as written
  eval::DistanceSource source = eval::DistanceSource::kGeometric;
  std::string boxes_of;   ///< name of the variant whose detections it scores
  YAML::Node depth_model; ///< eval.depth_model options (path "" = not run)
};

/// A video sequence every variant is tracked on (ablation.tracking.sequences[]).
struct AblationSequence {
  std::string name;  ///< table label and folder suffix (track_<name>)
  std::string path;  ///< MOTChallenge sequence folder (seqinfo.ini, img1/, gt/gt.txt)
  YAML::Node synth;  ///< {preset, frames, fps, imgsz, seed}: generated when missing; null = must exist
};

struct AblationPlan {
  std::string name;              ///< ablation.name (title of the report)
  std::string out;               ///< ablation.out, default runs/ablation-<name>
  std::string dataset;           ///< ablation.dataset.path (folder or dataset.yaml)
  std::string equirect_dataset;  ///< ablation.dataset.equirect
  YAML::Node synth;              ///< ablation.dataset.synth: {preset, n, seed, imgsz, perturb}; null = must exist
  std::vector<std::string> train_overrides;  ///< ablation.train_overrides + command line
  std::vector<AblationVariant> variants;
  std::vector<AblationBaseline> baselines;
  std::string split = "test";
  std::vector<double> shift_pp{0, 1, 5};
  std::string group_by = "auto";  ///< auto (condition when the split has ≥ 2) | condition | none
  bool speed = true;
  int speed_imgsz = 1024, speed_iters = 20, speed_warmup = 2;  // enough runs for a stable median
  std::string speed_precision = "auto";  ///< speed.precision / --precision: auto | fp32 | bf16 | fp16 | int8 (the detector; a depth model then runs fp32)
  /// ablation.tracking: each fisheye variant tracks each sequence (omnidist
  /// track, no video) into <folder>/track_<name>/ and is scored (eval-track).
  std::vector<AblationSequence> sequences;
  std::vector<double> tracking_bins;  ///< ablation.tracking.bins: distance-bin edges (m)

  /// From a loaded ablation file. `extra_overrides` (command line) are added
  /// to every variant's training config. ConfigError naming the key on bad input.
  static AblationPlan from_config(const Config& c, const std::vector<std::string>& extra_overrides = {});
  const AblationVariant* variant(const std::string& name) const;
  /// dataset.yaml of the fisheye dataset or of its equirect twin.
  std::string dataset_yaml(bool equirect) const;
};

struct AblationOptions {
  std::string only;     ///< process only this variant or baseline (name or folder); "" = all
  bool reeval = false;  ///< redo evaluations and speed tests even when their files exist
};

struct AblationOutcome {
  std::string out, manifest;
  std::vector<std::string> trained, skipped, failed;  ///< model names ("NAME: error" for failed)
};

AblationOutcome run_ablation(const AblationPlan& plan, const AblationOptions& opt = {});

/// Split of `plan` to group by: "condition" or "" (auto: when its meta has ≥ 2 conditions).
std::string resolve_group_by(const AblationPlan& plan, const std::string& dataset_yaml);
/// Machine description for the manifest (uname, cores, LibTorch version, threads, device).
Json machine_info();

/// Why a speed test looks timed on a loaded machine, "" when it does not: its
/// slowest forward + NMS run over twice its fastest, or the forward pass alone
/// slower than forward + NMS. speed.json records it ("loaded", "load_note")
/// and the report's speed table flags the row.
std::string timing_load_note(double min_ms, double max_ms, double forward_median_ms, double forward_post_median_ms);

}  // namespace omnidist::engine
