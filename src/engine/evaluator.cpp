#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/principal_shift.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/progress.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/geo_prior_setup.hpp"
#include "omnidist/eval/nms.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::engine {

std::vector<eval::Detection> detections_from_nms(const torch::Tensor& dets_in, const data::LetterboxInfo& lb,
                                                 const model::AnchorLayout& layout) {
  using L = model::AnchorLayout;
  std::vector<eval::Detection> out;
  if (!dets_in.defined() || dets_in.numel() == 0) return out;
  const auto dets = dets_in.to(torch::kCPU, torch::kFloat32).contiguous();
  OD_CHECK(dets.dim() == 2 && dets.size(1) == layout.det_columns(), "detections_from_nms: expected [n, ",
           layout.det_columns(), "], got ", dets.sizes());
  const int64_t dist_col = layout.det_column(model::Extra::kDistance);
  const int64_t scale_col = layout.det_column(model::Extra::kDistanceScale);
  const auto a = dets.accessor<float, 2>();
  const float W = static_cast<float>(lb.original.width), H = static_cast<float>(lb.original.height);
  out.reserve(dets.size(0));
  for (int64_t i = 0; i < dets.size(0); ++i) {
    const cv::Point2f p1 = lb.backward(cv::Point2f(a[i][0], a[i][1]));
    const cv::Point2f p2 = lb.backward(cv::Point2f(a[i][2], a[i][3]));
    eval::Detection d;
    d.x1 = std::clamp(p1.x, 0.f, W), d.y1 = std::clamp(p1.y, 0.f, H);
    d.x2 = std::clamp(p2.x, 0.f, W), d.y2 = std::clamp(p2.y, 0.f, H);
    d.score = a[i][L::kDetScore];
    d.cls = static_cast<int>(a[i][L::kDetClass]);
    d.distance = dist_col >= 0 ? a[i][dist_col] : -1.0f;
    d.distance_scale = scale_col >= 0 ? a[i][scale_col] : -1.0f;
    out.push_back(d);
  }
  return out;
}

Evaluator::Evaluator(model::Yolo model, EvalOptions opt, torch::Device device)
    : model_(std::move(model)), opt_(std::move(opt)), device_(device) {
  opt_.check_ranges();
}

data::LoaderOptions eval_loader_options(const EvalOptions& o, int stride) {
  data::LoaderOptions lo;
  lo.imgsz = o.imgsz;
  lo.stride = stride;
  lo.batch = o.batch;
  lo.workers = o.workers;
  lo.shuffle = false;
  lo.augment = data::TransformOptions::none();
  return lo;
}

eval::MetricsReport Evaluator::run(const data::Dataset& ds, eval::DistanceEstimator* estimator) {
  data::Loader loader(ds, eval_loader_options(opt_, static_cast<int>(model_->strides().back())));
  return run(loader, estimator);
}

eval::MetricsReport Evaluator::run(data::Loader& loader, eval::DistanceEstimator* estimator, const BatchHook& hook) {
  const auto& ds = loader.dataset();
  const int nc = model_->nc();
  OD_CHECK(ds.config().nc() == nc, "model has ", nc, " classes but dataset ", ds.config().root, " has ",
           ds.config().nc());
  const double d_max = ds.config().d_max > 0 ? ds.config().d_max : model_->options().distance_head().d_max();
  set_geo_prior_from_dataset(*model_, ds);  // the evaluated rig's nominal calibration, as Y7-Geo
  eval::MetricsEvaluator ev(metrics_options(opt_, ds.config(), d_max));
  const auto nms_opt = eval::NmsOptions()
                           .conf_thres(opt_.conf)
                           .iou_thres(opt_.iou)
                           .multi_label(opt_.multi_label)
                           .max_det(opt_.max_det);
  const bool was_training = model_->is_training();
  model_->eval();
  torch::NoGradGuard no_grad;
  std::unique_ptr<ProgressBar> bar;
  if (opt_.progress) bar = std::make_unique<ProgressBar>("eval " + ds.split(), loader.batches_per_epoch(), "batch");
  loader.start_epoch(0);
  while (auto b = loader.next()) {
    torch::Tensor images = b->images;
    if (opt_.shift_pp != 0) {
      std::vector<torch::Tensor> shifted;
      for (int64_t i = 0; i < b->size(); ++i)
        shifted.push_back(shift_images_x(images[i], opt_.shift_pp * b->info[i].letterbox.scale_x));
      images = torch::stack(shifted);
    }
    auto out = model_->forward(model::compat::to_channels_last(images.to(device_)));
    if (hook) hook(*b, out);
    const auto nms = eval::non_max_suppression(out.decoded, model_->layout(), nms_opt);
    for (int64_t i = 0; i < b->size(); ++i) {
      const auto& info = b->info[i];
      OD_CHECK(!info.augmented, "evaluation loader must not augment (image ", info.path, ")");
      eval::ImageRecord rec;
      rec.image = info.stem;
      rec.group = group_of(opt_.group_by, info.condition);
      rec.detections = detections_from_nms(nms[i], info.letterbox, model_->layout());
      if (estimator) {
        cv::Mat img;
        if (estimator->needs_image()) {
          img = cv::imread(info.path, cv::IMREAD_COLOR);
          if (img.empty()) throw InputError(info.path, 0, "cannot decode image for the distance estimator");
          img = shift_image_x(img, opt_.shift_pp);
        }
        estimator->estimate(img, info.original, rec.detections);
      }
      // Back to the unshifted image, where the ground truth lives.
      for (auto& d : rec.detections) d.x1 -= float(opt_.shift_pp), d.x2 -= float(opt_.shift_pp);
      for (const auto& o : info.original_objects)
        rec.truths.push_back({o.cls, o.box.x, o.box.y, o.box.x + o.box.width, o.box.y + o.box.height, o.distance});
      ev.process(rec);
    }
    if (bar) bar->update(1);
  }
  if (bar) bar->finish();
  model_->train(was_training);
  return ev.evaluate();
}

}  // namespace omnidist::engine
