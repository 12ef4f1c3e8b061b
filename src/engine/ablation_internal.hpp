#pragma once
// Steps of the ablation runner shared by ablation.cpp (plan, datasets,
// training, manifest) and ablation_eval.cpp (evaluation, baselines, speed).
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "omnidist/engine/ablation.hpp"

namespace omnidist::engine::ablation_detail {

std::string join(const std::string& a, const std::string& b);
/// <dir>/metrics.json for shift 0, <dir>/shift_<px>/metrics.json otherwise.
std::string metrics_rel(const std::string& folder, double px);
/// Shifts a model is evaluated at: all of the plan's for fisheye input, 0 for equirect.
std::vector<double> shifts_for(const AblationPlan& p, bool equirect);

/// Evaluate a trained variant at every shift (files that exist are kept unless `reeval`).
void evaluate_variant(const AblationPlan& p, const AblationVariant& v, bool reeval);
/// Score a baseline on the boxes of its variant; returns "" or the reason it was not run.
std::string evaluate_baseline(const AblationPlan& p, const AblationBaseline& b, bool reeval);
/// <folder>/speed.json for a variant.
void time_variant(const AblationPlan& p, const AblationVariant& v, bool reeval);
/// <folder>/track_<seq>/: the variant's best.ckpt tracks the sequence (its
/// img1/ frames; generated first when missing and the plan says how), then
/// metrics.json scores it against gt/gt.txt. Kept unless `reeval`.
void track_variant(const AblationPlan& p, const AblationVariant& v, const AblationSequence& q, bool reeval);
/// The file a depth-model baseline needs (depth_model.path, or .weights of a
/// native arch); "" when none is given.
std::string depth_model_file(const YAML::Node& depth_model);
/// <folder>/speed.json for a depth-model baseline: its variant's detector
/// (forward + NMS, from the variant's speed.json) plus the native
/// Depth-Anything-V2 forward on the speed.imgsz image at the baseline's
/// input_size; returns "" or why it was not timed.
std::string time_depth_baseline(const AblationPlan& p, const AblationBaseline& b, bool reeval);

}  // namespace omnidist::engine::ablation_detail
