// The public evaluate(): engine::run_eval (what `omnidist eval` runs) and its
// metrics.json read back as the API's values.
#include "omnidist/api/evaluation.hpp"

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/engine/eval_command.hpp"

namespace omnidist {

namespace {

Evaluation run(engine::EvalRequest r, const EvaluateOptions& o) {
  r.data = o.data;
  r.split = o.split;
  r.out = o.out;
  r.config = o.config;
  r.fuse = o.fuse;
  if (!o.device.empty()) r.overrides.push_back("device=" + o.device);
  r.overrides.insert(r.overrides.end(), o.overrides.begin(), o.overrides.end());
  const engine::EvalOutcome outcome = engine::run_eval(r);
  Evaluation e;
  e.metrics_path = outcome.metrics_path;
  e.metrics_json = read_file(outcome.metrics_path);
  const Json j = parse_json(e.metrics_json, outcome.metrics_path);
  if (const Json* overall = json_find(j, "overall"))
    for (const auto& [key, value] : overall->items())
      if (value.is_number()) e.overall[key] = value.get<double>();
  return e;
}

}  // namespace

Evaluation evaluate(const std::string& weights, const EvaluateOptions& options) {
  engine::EvalRequest r;
  r.weights = weights;
  return run(std::move(r), options);
}

Evaluation evaluate_predictions(const std::string& predictions, const EvaluateOptions& options) {
  engine::EvalRequest r;
  r.predictions = predictions;
  return run(std::move(r), options);
}

}  // namespace omnidist
