#include "omnidist/engine/evaluate_predictions.hpp"

#include <spdlog/spdlog.h>

#include "omnidist/core/progress.hpp"
#include "omnidist/engine/evaluator.hpp"

namespace omnidist::engine {

eval::MetricsReport evaluate_predictions(const data::Dataset& ds, const eval::PredictionMap& preds,
                                         const EvalOptions& o, eval::DistanceEstimator* estimator) {
  o.check_ranges();
  if (o.shift_pp != 0) throw ConfigError("eval.shift_pp", "shifts the image before inference: --weights only");
  eval::MetricsEvaluator ev(metrics_options(o, ds.config(), ds.config().d_max));
  data::Diagnostics diag;
  std::unique_ptr<ProgressBar> bar;
  if (o.progress) bar = std::make_unique<ProgressBar>("eval " + ds.split(), static_cast<int64_t>(ds.size()), "img");
  long skipped = 0;
  for (size_t i = 0; i < ds.size(); ++i) {
    // Decoding gives the image size (labels are normalised) and the pixels estimators may need.
    auto s = ds.load(i, &diag);
    if (bar) bar->update(1);
    if (!s) {
      ++skipped;
      continue;
    }
    eval::ImageRecord rec;
    rec.image = s->stem;
    rec.group = group_of(o.group_by, s->condition);
    if (auto it = preds.find(s->stem); it != preds.end()) rec.detections = it->second;
    if (estimator) estimator->estimate(s->image, s->image.size(), rec.detections);
    for (const auto& ob : s->objects)
      rec.truths.push_back({ob.cls, ob.box.x, ob.box.y, ob.box.x + ob.box.width, ob.box.y + ob.box.height, ob.distance});
    ev.process(rec);
  }
  if (bar) bar->finish();
  if (skipped) spdlog::warn("{} image(s) of split '{}' skipped (bad image or labels; see the warnings above)", skipped, ds.split());
  return ev.evaluate();
}

}  // namespace omnidist::engine
