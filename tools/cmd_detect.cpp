// `omnidist detect`; `omnidist detect --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
#include "track_command.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/engine/predictor_loading.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

void report(const engine::DetectSummary& s) {
  spdlog::info("{} frame(s), {} detection(s) in {:.1f} s ({:.1f} FPS); overlays and {} in {}", s.frames,
               s.detections, s.seconds, s.seconds > 0 ? s.frames / s.seconds : 0.0, fs::path(s.jsonl).filename().string(),
               s.out_dir);
  for (const auto& w : s.warnings) spdlog::warn("{} warning(s): {}", s.warnings.size(), w);
}

int run_detect(cli::Args& a) {
  std::string weights, source, out_flag, data_flag;
  std::optional<double> conf, iou;
  std::optional<std::string> distance, precision, device;
  std::optional<int> imgsz;
  bool no_fuse = false, track = false;
  a.option("--weights", weights, "checkpoint (.ckpt) or exported model (.onnx)")->required();
  a.option("--source", source, "an image, a folder of images or a video")->required();
  a.option("--out", out_flag, "output folder (default: detect/ next to the weights; detect2, detect3, ... when taken)");
  a.option("--conf", conf, "confidence threshold (sets detect.conf)");
  a.option("--iou", iou, "NMS IoU threshold (sets detect.iou)");
  a.option("--distance", distance, "learned | geometric | depth-model (sets eval.distance)");
  a.option("--data", data_flag, "DATASET.yaml: class names, and the calibration the estimators need");
  a.flag("--no-fuse", no_fuse, "keep Conv+BN unfused");
  a.option("--precision", precision, "auto | fp32 | bf16 | fp16 | int8 (sets precision)");
  a.flag("--track", track, "track the objects through a video, a folder of frames or a camera (as `omnidist track`)");
  a.option("--imgsz", imgsz, "sets data.imgsz (an ONNX file keeps its exported size)")->group("Shortcuts");
  a.option("--device", device, "auto | cpu | cuda | cuda:N (sets device)")->group("Shortcuts");
  a.operands();
  a.parse();

  std::vector<std::string> overrides = a.overrides();
  if (track) overrides.insert(overrides.begin(), cli::kTrackConf);
  if (conf) overrides.push_back(fmt::format("detect.conf={}", *conf));
  if (iou) overrides.push_back(fmt::format("detect.iou={}", *iou));
  if (distance) overrides.push_back("eval.distance=" + *distance);
  if (precision) overrides.push_back("precision=" + *precision);
  if (no_fuse) overrides.push_back("detect.fuse=false");
  if (imgsz) overrides.push_back(fmt::format("data.imgsz={}", *imgsz));
  if (device) overrides.push_back("device=" + *device);
  // Before the model loads (seconds for a large one): a typo in a path is
  // reported at once.
  if (!fs::exists(source) && !(track && engine::is_camera_index(source)))
    throw InputError(source, 0, "--source: no such file or folder");
  auto lp = engine::load_predictor(weights, overrides, data_flag);
  if (track) return cli::run_tracking(lp, weights, source, out_flag, {});
  const std::string out = out_flag.empty() ? engine::default_detect_dir(weights) : out_flag;
  report(engine::detect_source(*lp.predictor, source, out));
  return 0;
}

const char* const kMore = R"(
Writes the overlays (boxes with metres) and detections.jsonl to --out.
)";
}  // namespace

OD_COMMAND(detect, "run a checkpoint on an image, a folder or a video: overlays with metres + detections.jsonl", kMore, run_detect);
OD_COMMAND(predict, "alias of detect (as in YOLOv8)", kMore, run_detect);
