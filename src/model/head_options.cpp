#include "omnidist/model/head_options.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::model {

DistanceNorm parse_distance_norm(const std::string& s) {
  if (s == "linear") return DistanceNorm::kLinear;
  if (s == "log") return DistanceNorm::kLog;
  throw Error("dist_norm must be 'linear' or 'log', got '" + s + "'");
}

DistanceHeadKind parse_distance_head_kind(const std::string& s) {
  if (s == "learned") return DistanceHeadKind::kLearned;
  if (s == "geometric_prior") return DistanceHeadKind::kGeometricPrior;
  throw Error("distance_head must be 'learned' or 'geometric_prior', got '" + s + "'");
}

PriorHeight parse_prior_height(const std::string& s) {
  if (s == "nominal") return PriorHeight::kNominal;
  if (s == "predicted") return PriorHeight::kPredicted;
  throw Error("prior_height must be 'nominal' or 'predicted', got '" + s + "'");
}

std::string to_string(DistanceNorm n) { return n == DistanceNorm::kLog ? "log" : "linear"; }
std::string to_string(DistanceHeadKind k) {
  return k == DistanceHeadKind::kGeometricPrior ? "geometric_prior" : "learned";
}
std::string to_string(PriorHeight h) { return h == PriorHeight::kPredicted ? "predicted" : "nominal"; }

double normalize_distance(double d, const DistanceHeadOptions& o) {
  if (o.norm() == DistanceNorm::kLog) return std::log(d + 1.0) / std::log(o.d_max() + 1.0);
  return d / o.d_max();
}

double denormalize_distance(double y, const DistanceHeadOptions& o) {
  if (o.norm() == DistanceNorm::kLog) return std::exp(y * std::log(o.d_max() + 1.0)) - 1.0;
  return y * o.d_max();
}

}  // namespace omnidist::model
