#include "omnidist/engine/predictor_loading.hpp"

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/distance_calibration.hpp"
#include "omnidist/export/onnx_runner.hpp"

namespace omnidist::engine {

namespace fs = std::filesystem;

namespace {

// An exported model through OpenCV DNN: names, size and d_max from its metadata.
LoadedPredictor load_onnx(const std::string& weights, const std::string& data_flag, Config cfg) {
  if (cfg.get<std::string>("eval.distance") != "learned")
    throw Error("an ONNX model gives the learned distance only (--distance learned)");
  auto runner = std::make_shared<exporter::OnnxRunner>(weights);
  std::vector<std::string> names = runner->names();
  if (!data_flag.empty()) names = data::Dataset::open(data_flag, cfg.get<std::string>("data.val_split")).config().names;
  DecodedBackend b;
  b.forward = [runner](const torch::Tensor& x) { return runner->forward(x).decoded; };
  b.layout = runner->layout();
  b.height = runner->imgsz_h(), b.width = runner->imgsz_w();
  PredictOptions po = PredictOptions::from_config(cfg);
  po.imgsz = std::max(b.height, b.width);
  LoadedPredictor lp;
  lp.cfg = std::move(cfg);
  lp.predictor = std::make_unique<Predictor>(b, po, names);
  if (auto it = runner->metadata().find("distance_calibration");
      it != runner->metadata().end() && b.layout.has(model::Extra::kDistanceScale))
    lp.predictor->set_calibration(eval::IntervalCalibration::from_json(parse_json(it->second, weights), weights),
                                  lp.cfg.get<double>("eval.interval_level"));
  lp.backend = runner;
  return lp;
}

}  // namespace

LoadedPredictor load_predictor(const std::string& weights, const std::vector<std::string>& overrides,
                               const std::string& data_flag) {
  const Config peek = Config::defaults(overrides);
  if (!data_flag.empty() && !fs::exists(data_flag)) throw InputError(data_flag, 0, "--data: no such file");
  if (fs::path(weights).extension() == ".onnx") return load_onnx(weights, data_flag, peek);
  const bool fuse = peek.get<bool>("detect.fuse");
  const torch::Device device = device_from_string(peek.get<std::string>("device"));
  auto lm = load_model_checkpoint(weights, device, fuse, overrides);
  LoadedPredictor lp;
  lp.cfg = lm.cfg;
  apply_runtime(lp.cfg);
  // Class names come from the checkpoint (else the dataset); the geometric /
  // depth-model estimators need the dataset for its calibration.
  const std::string data_path = data_flag.empty() ? lp.cfg.get<std::string>("data.dataset") : data_flag;
  const std::string kind = lp.cfg.get<std::string>("eval.distance");
  std::vector<std::string> names = lm.names;
  if (!data_path.empty() && fs::exists(data_path) && (names.empty() || kind != "learned")) {
    auto ds = data::Dataset::open(data_path, lp.cfg.get<std::string>("data.val_split"));
    if (names.empty()) names = ds.config().names;
    if (kind != "learned") lp.estimator = eval::make_distance_estimator(kind, lp.cfg, ds, lm.d_max);
  } else if (kind != "learned") {
    throw Error("--distance " + kind + " needs the dataset (--data DATASET.yaml) for its calibration");
  }
  if (names.empty())
    for (int c = 0; c < lm.nc; ++c) names.push_back(std::to_string(c));
  lp.predictor = std::make_unique<Predictor>(lm.model, PredictOptions::from_config(lp.cfg), names, device,
                                             lp.estimator.get());
  if (kind == "learned")
    if (auto cal = checkpoint_calibration(lm, weights))
      lp.predictor->set_calibration(*cal, lp.cfg.get<double>("eval.interval_level"));
  return lp;
}

}  // namespace omnidist::engine
