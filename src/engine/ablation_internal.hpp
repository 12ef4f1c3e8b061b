#pragma once
// Steps of the ablation runner shared by ablation.cpp (plan, datasets,
// training, manifest) and ablation_eval.cpp (evaluation, baselines, speed).
#include <string>
#include <vector>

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

}  // namespace omnidist::engine::ablation_detail
