#include "omnidist/engine/int8_calibration.hpp"

#include <spdlog/spdlog.h>

#include <opencv2/imgproc.hpp>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/diagnostics.hpp"
#include "omnidist/data/letterbox.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::engine {

model::Int8CalibrationOptions int8_options(const Config& cfg) {
  model::Int8CalibrationOptions o;
  o.method = model::parse_clip_method(cfg.get<std::string>("quant.method"));
  o.percentile = cfg.get<double>("quant.percentile");
  o.fp32_stem = cfg.get<int>("quant.fp32_stem");
  return o;
}

std::vector<torch::Tensor> calibration_images(const std::string& data_path, const std::string& split, int n,
                                              int imgsz) {
  auto ds = data::Dataset::open(data_path, split);
  if (ds.empty()) throw Error("int8 calibration: split '" + split + "' of " + data_path + " has no images");
  data::Diagnostics diag;
  std::vector<torch::Tensor> out;
  const std::size_t count = std::min<std::size_t>(std::size_t(n), ds.size());
  for (std::size_t k = 0; k < count; ++k) {
    const std::size_t i = k * ds.size() / count;  // evenly spaced through the split
    auto s = ds.load(i, &diag);
    if (!s) continue;
    data::LetterboxOptions lo;
    lo.target = {imgsz, imgsz};
    cv::Mat rgb;
    cv::cvtColor(data::letterbox(s->image, lo), rgb, cv::COLOR_BGR2RGB);
    out.push_back(torch::from_blob(rgb.data, {1, rgb.rows, rgb.cols, 3}, torch::kUInt8)
                      .permute({0, 3, 1, 2})
                      .to(torch::kFloat32)
                      .div(255.0)
                      .contiguous());
  }
  if (diag.count() > 0) spdlog::warn("int8 calibration: {} image(s) skipped (unreadable)", diag.count());
  if (out.empty()) throw Error("int8 calibration: no image of '" + split + "' in " + data_path + " could be read");
  return out;
}

namespace {

model::Int8Calibration calibrate_loaded(LoadedModel& lm, const std::string& data, const std::string& split) {
  Config& cfg = lm.cfg;
  const RunInputs in = RunInputs::from_config(cfg, data);
  const std::string& data_path = in.dataset;
  if (data_path.empty()) throw Error("int8 calibration: no dataset (give --data DATASET.yaml)");
  const std::string sp = split.empty() ? in.train_split : split;
  const int n = cfg.get<int>("quant.calib_images");
  auto images = calibration_images(data_path, sp, n, data::LoaderOptions::from_config(cfg, /*train=*/false).imgsz);
  const auto device = lm.model->anchors().device();
  for (auto& x : images) x = x.to(device);
  const auto o = int8_options(cfg);
  spdlog::info("int8 calibration: {} images of {} ({}), clip method {}", images.size(), data_path, sp,
               model::clip_method_name(o.method));
  return model::calibrate_int8(*lm.model, images, o);
}

}  // namespace

model::Int8Calibration quantize_checkpoint(const std::string& weights, const std::string& data,
                                           const std::string& split, const std::string& out,
                                           const std::vector<std::string>& overrides) {
  auto ov = overrides;
  ov.push_back("precision=fp32");  // calibration observes the fp32 model
  LoadedModel lm = load_model_checkpoint(weights, device_from_overrides(ov), /*fuse=*/true, ov);
  apply_runtime(lm.cfg);
  const auto cal = calibrate_loaded(lm, data, split);
  remove_dead_temp_copies(out.empty() ? weights : out);  // a kill during an earlier rewrite left its copy
  model::Checkpoint c = model::load_checkpoint(weights);
  c.strings[model::kInt8CalibrationKey] = cal.to_json();
  model::save_checkpoint(out.empty() ? weights : out, c);
  spdlog::info("{}: int8 calibration of {} convolutions stored", out.empty() ? weights : out, cal.input_scales.size());
  return cal;
}

void prepare_int8(LoadedModel& lm, const std::string& source) {
  OD_CHECK(lm.model->fused(), "int8: the model must be loaded fused");
  model::Int8Calibration cal;
  if (!lm.int8_calibration.empty()) {
    cal = model::Int8Calibration::from_json(lm.int8_calibration, source);
    if (cal.fp32_stem != lm.cfg.get<int>("quant.fp32_stem"))
      spdlog::warn("int8: {} was calibrated with quant.fp32_stem {}; using that, not {}", source, cal.fp32_stem,
                   lm.cfg.get<int>("quant.fp32_stem"));
    spdlog::info("int8: the calibration stored in {} ({} images, {})", source, cal.images, cal.method);
  } else {
    if (RunInputs::from_config(lm.cfg).dataset.empty())
      throw InputError(source, 0, "precision int8: the checkpoint holds no int8 calibration and its config names no "
                                  "dataset; run `omnidist quantize --weights " + source + " --data DATASET.yaml`");
    cal = calibrate_loaded(lm, "", "");
  }
  model::apply_int8(*lm.model, cal, source);
  spdlog::info("int8 inference: {} convolutions in int8; the first {} layer(s) and the output layers stay fp32",
               model::int8_site_count(*lm.model), cal.fp32_stem);
}

}  // namespace omnidist::engine
