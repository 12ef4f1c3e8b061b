// `omnidist export`; `omnidist export --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/model/checkpoint_slim.hpp"

namespace {

using namespace omnidist;
namespace fs = std::filesystem;

std::pair<int, int> parse_imgsz(const std::string& s) {
  try {
    const auto c = s.find_first_of(",x");
    if (c == std::string::npos) return {std::stoi(s), std::stoi(s)};
    return {std::stoi(s.substr(0, c)), std::stoi(s.substr(c + 1))};
  } catch (...) {
    throw Error("export: --imgsz expects N or H,W, got '" + s + "'");
  }
}

std::string size_mb(const std::string& path) { return fmt::format("{:.1f} MB", double(fs::file_size(path)) / 1e6); }

int run_export(cli::Args& a) {
  std::string weights, out, format = "onnx", precision = "fp32";
  std::optional<std::string> imgsz;
  bool fuse = false, dynamic_batch = false, with_nms = false;
  double iou = 0.45, conf = 0.25;
  int max_det = 300;
  a.option("--weights", weights, "checkpoint to export")->required();
  a.option("--out", out, "file to write")->required();
  a.option("--format", format, "onnx | ckpt");
  a.option("--imgsz", imgsz, "N or H,W (onnx; default: the checkpoint's data.imgsz)");
  a.option("--precision", precision, "fp32 | fp16");
  a.flag("--fuse", fuse, "accepted; the exported graph is always fused (docs/deploy.md)");
  a.flag("--dynamic-batch", dynamic_batch, "onnx: a dynamic batch dimension");
  a.flag("--with-nms", with_nms, "onnx: NMS inside the graph");
  a.option("--iou", iou, "--with-nms: IoU threshold (the range of detect.iou)");
  a.option("--conf", conf, "--with-nms: confidence threshold (the range of detect.conf)");
  a.option("--max-det", max_det, "--with-nms: detections per image (the range of detect.max_det)");
  a.parse();
  // The graph's NMS is detect's: the same rules as those keys.
  check_range("detect.iou", iou);
  check_range("detect.conf", conf);
  check_range("detect.max_det", max_det);
  if (precision != "fp32" && precision != "fp16") throw Error("export: --precision must be fp32 or fp16, not '" + precision + "'");

  const model::Checkpoint ckpt = model::load_checkpoint(weights);  // refuses files of another format
  if (format == "ckpt") {
    if (imgsz || dynamic_batch || with_nms) throw Error("export --format ckpt: --imgsz, --dynamic-batch and --with-nms are ONNX options");
    model::save_checkpoint(out, model::inference_checkpoint(ckpt, precision == "fp16"));
    spdlog::info("{} ({}) → inference-only {} ({}, {} weights)", weights, size_mb(weights), out, size_mb(out), precision);
    return 0;
  }
  if (format != "onnx") throw Error("export: --format must be onnx or ckpt, not '" + format + "'");

  auto lm = engine::load_model_checkpoint(weights, torch::kCPU, /*fuse=*/false);
  exporter::OnnxExportOptions o;
  std::tie(o.imgsz_h, o.imgsz_w) = parse_imgsz(imgsz ? *imgsz : std::to_string(lm.cfg.get<int>("data.imgsz")));
  o.fp16 = precision == "fp16";
  o.dynamic_batch = dynamic_batch;
  o.with_nms = with_nms;
  o.nms_iou = iou, o.nms_conf = conf, o.nms_max_det = max_det;
  o.metadata["names"] = model::join_names(lm.names);
  for (const char* k : {model::kCalibrationKey, model::kCalibrationFileKey})
    if (auto it = ckpt.strings.find(k); it != ckpt.strings.end()) o.metadata[k] = it->second;
  o.metadata["source_checkpoint"] = fs::path(weights).filename().string();
  o.metadata["epoch"] = std::to_string(ckpt.epoch);
  exporter::write_onnx(out, *lm.model, o);  // checker + shape inference before writing
  const auto rep = exporter::check_onnx_file(out);
  std::string outs;
  for (const auto& n : rep.outputs) {
    outs += (outs.empty() ? "" : ", ") + n + " [";
    const auto& s = rep.shapes.at(n);
    for (size_t i = 0; i < s.size(); ++i) outs += (i ? "," : "") + (s[i] < 0 ? std::string("?") : std::to_string(s[i]));
    outs += "]";
  }
  spdlog::info("{} → {} ({}, opset {}, {}): checker and shape inference passed; outputs {}", weights, out, size_mb(out),
               rep.opset, precision, outs);
  return 0;
}

const char* const kMore = R"(
  --format onnx  the fused graph with the decode (boxes px, scores, distance m, camera height),
                 class names / d_max / strides / calibration as metadata (docs/deploy.md);
                 --imgsz defaults to the checkpoint's data.imgsz
  --format ckpt  an inference-only checkpoint (EMA weights, config, names, calibration)
)";
}  // namespace

OD_COMMAND(export, "export a checkpoint: ONNX (OpenCV DNN, TensorRT, ONNX Runtime) or an inference-only checkpoint", kMore, run_export);
