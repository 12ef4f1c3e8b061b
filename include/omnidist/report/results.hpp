#pragma once
// The results of one ablation run folder (runs/ablation-<name>/), as written
// by `omnidist ablate`: ablation.json (the manifest) names every model and
// baseline, its status, its resolved config and the metrics files of each
// principal-point shift and of the speed test, all relative to the folder.
//
//   auto r = load_ablation_results("runs/ablation-synth-loaf");
//   for (auto& m : r.models) if (auto* f = m.at_shift(0)) use(metric(f->json, {"overall", "abs_err"}));
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "omnidist/core/json_io.hpp"

namespace omnidist::report {

struct MetricsFile {
  std::string path;  ///< relative to the ablation folder
  Json json;
};

struct ModelResult {
  std::string name;      ///< display name, e.g. Y7-D
  std::string folder;    ///< relative to the ablation folder
  std::string kind;      ///< variant | baseline
  std::string status;    ///< "ok" or why it has no numbers ("not run: ...")
  std::string config;    ///< resolved config, relative path
  std::string boxes_of;  ///< baselines: the variant whose boxes they score
  std::vector<std::pair<double, MetricsFile>> shifts;  ///< principal-point shift px → metrics, ascending
  std::optional<MetricsFile> speed;                    ///< speed.json
  std::vector<std::pair<std::string, MetricsFile>> tracking;  ///< sequence → track_<seq>/metrics.json (eval-track)

  bool baseline() const { return kind == "baseline"; }
  bool ok() const { return status == "ok"; }
  const MetricsFile* at_shift(double px) const;
};

struct AblationResults {
  std::string dir;
  Json manifest;
  std::vector<ModelResult> models;
  std::vector<double> shift_pp;
};

/// Reads <dir>/ablation.json and every metrics file it names. InputError
/// naming the file when the manifest or a named file is missing or malformed.
AblationResults load_ablation_results(const std::string& dir);

/// Number at a key path ({"overall", "abs_err"}); NaN when absent or null.
double metric(const Json& j, const std::vector<std::string>& path);

/// "1" for 1.0, "0.5" for 0.5 (metrics keys and folder names of shifts).
std::string shift_key(double px);

}  // namespace omnidist::report
