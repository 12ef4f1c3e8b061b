// `omnidist detect`; its usage text (kUsage, below) is what `omnidist detect --help` prints.
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/predictor.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

int run_detect(cli::Args& a) {
  const std::string weights = a.require("weights");
  const std::string source = a.require("source");
  const std::string out_flag = a.get("out");
  const auto conf = a.opt("conf");
  const auto iou = a.opt("iou");
  const auto distance = a.opt("distance");
  const std::string data_flag = a.get("data");
  const bool no_fuse = a.flag("no-fuse");
  const auto precision = a.opt("precision");
  a.finish();

  std::vector<std::string> overrides = a.overrides();
  if (conf) overrides.push_back("detect.conf=" + *conf);
  if (iou) overrides.push_back("detect.iou=" + *iou);
  if (distance) overrides.push_back("eval.distance=" + *distance);
  if (precision) overrides.push_back("precision=" + *precision);
  const Config peek = Config::defaults(overrides);
  const bool fuse = !no_fuse && peek.get<bool>("detect.fuse");
  const torch::Device device = engine::device_from_string(peek.get<std::string>("device"));
  auto lm = engine::load_model_checkpoint(weights, device, fuse, overrides);
  const Config& cfg = lm.cfg;
  if (int t = cfg.get<int>("threads"); t >= 0) setup_threads(t);

  // Class names and (for geometric / depth-model) calibration come from the dataset.
  const std::string data_path = data_flag.empty() ? cfg.get<std::string>("data.dataset") : data_flag;
  const std::string kind = cfg.get<std::string>("eval.distance");
  std::vector<std::string> names;
  std::unique_ptr<eval::DistanceEstimator> est;
  if (!data_path.empty() && fs::exists(data_path)) {
    auto ds = data::Dataset::open(data_path, cfg.get<std::string>("data.val_split"));
    names = ds.config().names;
    if (kind != "learned") est = eval::make_distance_estimator(kind, cfg, ds, lm.d_max);
  } else if (kind != "learned") {
    throw Error("detect: --distance " + kind + " needs the dataset (--data DATASET.yaml) for its calibration");
  }
  if (names.empty())
    for (int c = 0; c < lm.nc; ++c) names.push_back(std::to_string(c));

  const std::string out = out_flag.empty() ? (fs::path(weights).parent_path() / "detect").string() : out_flag;
  engine::Predictor p(lm.model, engine::PredictOptions::from_config(cfg), names, device, est.get());
  auto s = engine::detect_source(p, source, out);
  spdlog::info("{} frame(s), {} detection(s) in {:.1f} s ({:.1f} FPS); overlays and {} in {}", s.frames,
               s.detections, s.seconds, s.seconds > 0 ? s.frames / s.seconds : 0.0, fs::path(s.jsonl).filename().string(),
               s.out_dir);
  return 0;
}

const char* const kUsage = R"(omnidist detect --weights CKPT --source IMG|DIR|VIDEO [--out DIR] [--conf 0.25] [--iou 0.45]
                [--distance learned|geometric|depth-model] [--data DATASET.yaml] [--no-fuse]
                [--precision auto|fp32|bf16|fp16] [key=value ...]
)";
}  // namespace

OD_COMMAND(detect, "run a checkpoint on an image, a folder or a video: overlays with metres + detections.jsonl", kUsage, run_detect);
