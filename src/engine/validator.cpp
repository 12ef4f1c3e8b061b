#include "omnidist/engine/validator.hpp"

#include <spdlog/spdlog.h>

#include <cmath>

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
  OD_CHECK(t.loaders().val, "validate_metrics: the trainer has no validation loader");
  EvalOptions o = t.settings().eval;
  o.shift_pp = 0;  // validation scores the plain images with the learned head
  o.progress = true;
  Evaluator ev(t.eval_model(), o, t.run().device);
  auto sum = loss::LossItems::zeros();
  long n = 0;
  // val_batch0..2_labels.jpg / _pred.jpg: ground truth and predictions side by side.
  const bool mosaics = t.is_main() && t.settings().plots && !t.run().dir.empty();
  const auto nms_opt =
      eval::NmsOptions().conf_thres(o.conf).iou_thres(o.iou).multi_label(o.multi_label).max_det(o.max_det);
  int batch_i = 0;
  auto hook = [&](const data::Batch& b, const model::ModelOutput& out) {
    if (mosaics && batch_i < 3) {
      const auto preds = eval::non_max_suppression(out.decoded, t.modules().model->layout(), nms_opt);
      const std::string stem = t.run().dir + "/val_batch" + std::to_string(batch_i);
      save_jpg(stem + "_labels.jpg", batch_mosaic(b, t.class_names()));
      save_jpg(stem + "_pred.jpg", batch_mosaic(b, t.class_names(), &preds));
    }
    ++batch_i;
    if (!t.modules().val_criterion) return;
    auto r = (*t.modules().val_criterion)(out.levels, b.targets.to(t.run().device), out.height_logit, b.heights.to(t.run().device));
    sum.add(r.items);
    ++n;
  };
  const auto rep = ev.run(*t.loaders().val, nullptr, hook);
  const auto& m = rep.overall;
  if (m.n_images == 0)
    throw Error("validation read no image of the val split (" + std::to_string(t.loaders().val->dataset().size()) +
                " listed; every one was skipped, see the warnings above): the run cannot be judged");
  ValMetrics v;
  v.values = sum.named("val/", double(n));
  v.values.emplace_back("metrics/precision", m.precision);
  v.values.emplace_back("metrics/recall", m.recall);
  v.values.emplace_back("metrics/map50", m.map50);
  v.values.emplace_back("metrics/map50_95", m.map50_95);
  v.values.emplace_back("metrics/abs_err", m.distance.abs_err);
  v.values.emplace_back("metrics/w_err", m.distance.w_err);
  v.fitness = fitness(m, t.settings().fitness_dist_weight, t.d_max());
  spdlog::info("validation ({} images, {} matched distance pairs):\n{}", m.n_images, m.distance.n_matched,
               eval::class_table(m));
  v.report = std::make_shared<const eval::MetricsReport>(rep);
  return v;
}

Trainer::ValidateFn metrics_validator() {
  return [](Trainer& t) { return validate_metrics(t); };
}

}  // namespace omnidist::engine
