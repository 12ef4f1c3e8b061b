// The public Detector: engine::load_predictor (the loading `omnidist detect`
// runs) behind a pimpl, its detections as the API's objects.
#include "omnidist/api/detector.hpp"

#include <fmt/format.h>

#include "conversion.hpp"
#include "detector_impl.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/version.hpp"
#include "omnidist/engine/predictor_loading.hpp"

namespace omnidist {

std::string version() { return kVersion; }

namespace {

// The overrides `omnidist detect` makes of its flags, in its order.
std::vector<std::string> detector_overrides(const DetectorOptions& o) {
  std::vector<std::string> ov;
  if (!o.device.empty()) ov.push_back("device=" + o.device);
  if (o.conf) ov.push_back(fmt::format("detect.conf={}", *o.conf));
  if (o.iou) ov.push_back(fmt::format("detect.iou={}", *o.iou));
  if (o.max_det) ov.push_back(fmt::format("detect.max_det={}", *o.max_det));
  if (!o.distance.empty()) ov.push_back("eval.distance=" + o.distance);
  if (!o.precision.empty()) ov.push_back("precision=" + o.precision);
  if (!o.fuse) ov.push_back("detect.fuse=false");
  ov.insert(ov.end(), o.overrides.begin(), o.overrides.end());
  return ov;
}

}  // namespace

Detector::Detector(const std::string& weights, const DetectorOptions& options) : impl_(std::make_unique<Impl>()) {
  impl_->loaded = engine::load_predictor(weights, detector_overrides(options), options.data);
}

Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

std::vector<Object> Detector::detect(const cv::Mat& bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw Error(fmt::format("Detector::detect: expects a BGR uint8 image (CV_8UC3), got {}x{} of type {}", bgr.cols,
                            bgr.rows, bgr.type()));
  engine::Predictor& p = *impl_->loaded.predictor;
  const auto dets = p.predict(bgr);
  std::vector<Object> out;
  out.reserve(dets.size());
  for (const auto& d : dets) out.push_back(api::to_object(d, p.names(), p.interval_level(), p.camera_height()));
  return out;
}

std::vector<std::vector<Object>> Detector::detect(const std::vector<cv::Mat>& bgr) {
  std::vector<std::vector<Object>> out;
  out.reserve(bgr.size());
  for (const auto& img : bgr) out.push_back(detect(img));
  return out;
}

cv::Mat Detector::draw(const cv::Mat& bgr, const std::vector<Object>& objects) const {
  std::vector<eval::Detection> dets;
  dets.reserve(objects.size());
  for (const auto& o : objects) dets.push_back(api::to_detection(o));
  return impl_->loaded.predictor->draw(bgr, dets);
}

const std::vector<std::string>& Detector::names() const { return impl_->loaded.predictor->names(); }

std::string Detector::config_yaml() const { return impl_->loaded.cfg.dump(); }

}  // namespace omnidist
