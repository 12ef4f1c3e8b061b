// The trainer's validator and the scorer of external predictions files.
#include <spdlog/spdlog.h>

#include <cmath>

#include "omnidist/core/progress.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/batch_plots.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/eval/console_table.hpp"
#include "omnidist/eval/nms.hpp"

namespace omnidist::engine {

double fitness(const eval::Metrics& m, double dist_weight, double d_max) {
  double f = 0.1 * m.map50 + 0.9 * m.map50_95;
  if (dist_weight > 0 && d_max > 0 && std::isfinite(m.distance.abs_err))
    f += dist_weight * (1.0 - std::min(1.0, m.distance.abs_err / d_max));
  return f;
}

ValMetrics validate_metrics(Trainer& t) {
  OD_CHECK(t.val_loader, "validate_metrics: the trainer has no validation loader");
  EvalOptions o = EvalOptions::from_config(t.cfg);
  o.shift_pp = 0;  // validation scores the plain images with the learned head
  o.progress = true;
  Evaluator ev(t.eval_model(), o, t.device);
  auto sum = torch::zeros({5});
  long n = 0;
  // val_batch0..2_labels.jpg / _pred.jpg: ground truth and predictions side by side.
  const bool mosaics = t.is_main() && t.cfg.get<bool>("train.plots") && !t.run_dir.empty();
  const auto nms_opt =
      eval::NmsOptions().conf_thres(o.conf).iou_thres(o.iou).multi_label(o.multi_label).max_det(o.max_det);
  int batch_i = 0;
  auto hook = [&](const data::Batch& b, const model::ModelOutput& out) {
    if (mosaics && batch_i < 3) {
      const auto preds = eval::non_max_suppression(out.decoded, t.nc(), nms_opt);
      const std::string stem = t.run_dir + "/val_batch" + std::to_string(batch_i);
      save_jpg(stem + "_labels.jpg", batch_mosaic(b, t.class_names()));
      save_jpg(stem + "_pred.jpg", batch_mosaic(b, t.class_names(), &preds));
    }
    ++batch_i;
    if (!t.val_criterion) return;
    auto r = (*t.val_criterion)(out.levels, b.targets.to(t.device), out.height_logit, b.heights.to(t.device));
    sum += r.items.cpu();
    ++n;
  };
  const auto rep = ev.run(*t.val_loader, nullptr, hook);
  const auto& m = rep.overall;
  ValMetrics v;
  double total = 0;
  for (int k = 0; k < 5; ++k) {
    const double x = n ? sum[k].item<double>() / n : 0.0;
    total += x;
    v.values.emplace_back("val/" + loss::LossResult::names()[k], x);
  }
  v.values.emplace_back("val/total", total);
  v.values.emplace_back("metrics/precision", m.precision);
  v.values.emplace_back("metrics/recall", m.recall);
  v.values.emplace_back("metrics/map50", m.map50);
  v.values.emplace_back("metrics/map50_95", m.map50_95);
  v.values.emplace_back("metrics/abs_err", m.distance.abs_err);
  v.values.emplace_back("metrics/w_err", m.distance.w_err);
  v.fitness = fitness(m, t.cfg.get<double>("train.fitness_dist_weight"), t.d_max());
  spdlog::info("validation ({} images, {} matched distance pairs):\n{}", m.n_images, m.distance.n_matched,
               eval::class_table(m));
  v.report = std::make_shared<const eval::MetricsReport>(rep);
  return v;
}

Trainer::ValidateFn metrics_validator() {
  return [](Trainer& t) { return validate_metrics(t); };
}

eval::MetricsReport evaluate_predictions(const data::Dataset& ds, const eval::PredictionMap& preds,
                                         const EvalOptions& o, eval::DistanceEstimator* estimator) {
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
