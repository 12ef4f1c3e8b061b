// `omnidist detect`; `omnidist detect --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/export/onnx_runner.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

void report(const engine::DetectSummary& s) {
  spdlog::info("{} frame(s), {} detection(s) in {:.1f} s ({:.1f} FPS); overlays and {} in {}", s.frames,
               s.detections, s.seconds, s.seconds > 0 ? s.frames / s.seconds : 0.0, fs::path(s.jsonl).filename().string(),
               s.out_dir);
  for (const auto& w : s.warnings) spdlog::warn("{} warning(s): {}", s.warnings.size(), w);
}

// An exported model through OpenCV DNN: names, size and d_max from its metadata.
int detect_onnx(const std::string& weights, const std::string& source, const std::string& out_flag,
                const std::string& data_flag, const Config& cfg) {
  if (cfg.get<std::string>("eval.distance") != "learned")
    throw Error("detect: an ONNX model gives the learned distance only (--distance learned)");
  auto runner = std::make_shared<exporter::OnnxRunner>(weights);
  std::vector<std::string> names = runner->names();
  if (!data_flag.empty()) names = data::Dataset::open(data_flag, cfg.get<std::string>("data.val_split")).config().names;
  engine::DecodedBackend b;
  b.forward = [runner](const torch::Tensor& x) { return runner->forward(x).decoded; };
  b.nc = runner->nc();
  b.height = runner->imgsz_h(), b.width = runner->imgsz_w();
  engine::PredictOptions po = engine::PredictOptions::from_config(cfg);
  po.imgsz = std::max(b.height, b.width);
  engine::Predictor p(b, po, names);
  const std::string out = out_flag.empty() ? engine::default_detect_dir(weights) : out_flag;
  report(engine::detect_source(p, source, out));
  return 0;
}

int run_detect(cli::Args& a) {
  std::string weights, source, out_flag, data_flag;
  std::optional<double> conf, iou;
  std::optional<std::string> distance, precision;
  bool no_fuse = false;
  a.option("--weights", weights, "checkpoint (.ckpt) or exported model (.onnx)")->required();
  a.option("--source", source, "an image, a folder of images or a video")->required();
  a.option("--out", out_flag, "output folder (default: detect/ next to the weights; detect2, detect3, ... when taken)");
  a.option("--conf", conf, "confidence threshold (sets detect.conf)");
  a.option("--iou", iou, "NMS IoU threshold (sets detect.iou)");
  a.option("--distance", distance, "learned | geometric | depth-model (sets eval.distance)");
  a.option("--data", data_flag, "DATASET.yaml: class names, and the calibration the estimators need");
  a.flag("--no-fuse", no_fuse, "keep Conv+BN unfused");
  a.option("--precision", precision, "auto | fp32 | bf16 | fp16 (sets precision)");
  a.operands();
  a.parse();

  std::vector<std::string> overrides = a.overrides();
  if (conf) overrides.push_back(fmt::format("detect.conf={}", *conf));
  if (iou) overrides.push_back(fmt::format("detect.iou={}", *iou));
  if (distance) overrides.push_back("eval.distance=" + *distance);
  if (precision) overrides.push_back("precision=" + *precision);
  const Config peek = Config::defaults(overrides);
  // Before the model loads (seconds for a large one): a typo in a path is
  // reported at once.
  if (!fs::exists(source)) throw InputError(source, 0, "--source: no such file or folder");
  if (!data_flag.empty() && !fs::exists(data_flag)) throw InputError(data_flag, 0, "--data: no such file");
  if (fs::path(weights).extension() == ".onnx") return detect_onnx(weights, source, out_flag, data_flag, peek);
  const bool fuse = !no_fuse && peek.get<bool>("detect.fuse");
  const torch::Device device = engine::device_from_string(peek.get<std::string>("device"));
  auto lm = engine::load_model_checkpoint(weights, device, fuse, overrides);
  const Config& cfg = lm.cfg;
  apply_runtime(cfg);

  // Class names come from the checkpoint (else the dataset); the geometric /
  // depth-model estimators need the dataset for its calibration.
  const std::string data_path = data_flag.empty() ? cfg.get<std::string>("data.dataset") : data_flag;
  const std::string kind = cfg.get<std::string>("eval.distance");
  std::vector<std::string> names = lm.names;
  std::unique_ptr<eval::DistanceEstimator> est;
  if (!data_path.empty() && fs::exists(data_path) && (names.empty() || kind != "learned")) {
    auto ds = data::Dataset::open(data_path, cfg.get<std::string>("data.val_split"));
    if (names.empty()) names = ds.config().names;
    if (kind != "learned") est = eval::make_distance_estimator(kind, cfg, ds, lm.d_max);
  } else if (kind != "learned") {
    throw Error("detect: --distance " + kind + " needs the dataset (--data DATASET.yaml) for its calibration");
  }
  if (names.empty())
    for (int c = 0; c < lm.nc; ++c) names.push_back(std::to_string(c));

  const std::string out = out_flag.empty() ? engine::default_detect_dir(weights) : out_flag;
  engine::Predictor p(lm.model, engine::PredictOptions::from_config(cfg), names, device, est.get());
  report(engine::detect_source(p, source, out));
  return 0;
}

const char* const kMore = R"(
Writes the overlays (boxes with metres) and detections.jsonl to --out.
)";
}  // namespace

OD_COMMAND(detect, "run a checkpoint on an image, a folder or a video: overlays with metres + detections.jsonl", kMore, run_detect);
OD_COMMAND(predict, "alias of detect (as in YOLOv8)", kMore, run_detect);
