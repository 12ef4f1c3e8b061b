#include "omnidist/engine/predictor_loading.hpp"

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/distance_calibration.hpp"
#include "omnidist/engine/eval_options.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/export/onnx_runner.hpp"

namespace omnidist::engine {

namespace fs = std::filesystem;

namespace {

// An exported model through OpenCV DNN: names, size and d_max from its metadata.
LoadedPredictor load_onnx(const std::string& weights, const std::string& data_flag, Config cfg) {
  const EvalOptions eo = EvalOptions::from_config(cfg);
  if (eo.distance != eval::DistanceSource::kLearned)
    throw Error("an ONNX model gives the learned distance only (--distance learned)");
  auto runner = std::make_shared<exporter::OnnxRunner>(weights);
  std::vector<std::string> names = runner->names();
  if (!data_flag.empty()) names = data::Dataset::open(data_flag, RunInputs::from_config(cfg).val_split).config().names;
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
                                  eo.interval_level);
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
  const torch::Device device = RunInputs::from_config(peek).torch_device();
  auto lm = load_model_checkpoint(weights, device, fuse, overrides);
  LoadedPredictor lp;
  lp.cfg = lm.cfg;
  apply_runtime(lp.cfg);
  // Class names come from the checkpoint (else the dataset); the geometric /
  // depth-model estimators need the dataset for its calibration.
  const RunInputs in = RunInputs::from_config(lp.cfg, data_flag);
  const std::string& data_path = in.dataset;
  const EvalOptions eo = EvalOptions::from_config(lp.cfg);
  const eval::DistanceSource kind = eo.distance;
  const bool learned = kind == eval::DistanceSource::kLearned;
  std::vector<std::string> names = lm.names;
  if (!data_path.empty() && fs::exists(data_path) && (names.empty() || !learned)) {
    auto ds = data::Dataset::open(data_path, in.val_split);
    if (names.empty()) names = ds.config().names;
    if (!learned) lp.estimator = eval::make_distance_estimator(kind, in.estimator_inputs(lp.cfg, ds, lm.d_max));
  } else if (!learned) {
    throw Error("--distance " + eval::to_string(kind) + " needs the dataset (--data DATASET.yaml) for its calibration");
  }
  if (names.empty())
    for (int c = 0; c < lm.nc; ++c) names.push_back(std::to_string(c));
  lp.predictor = std::make_unique<Predictor>(lm.model, PredictOptions::from_config(lp.cfg), names, device,
                                             lp.estimator.get());
  if (learned)
    if (auto cal = checkpoint_calibration(lm, weights))
      lp.predictor->set_calibration(*cal, eo.interval_level);
  return lp;
}

}  // namespace omnidist::engine
