// `omnidist export`; its usage text (kUsage, below) is what `omnidist export --help` prints.
#include <spdlog/spdlog.h>

#include <filesystem>

#include "cli.hpp"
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

std::string size_mb(const std::string& path) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f MB", double(fs::file_size(path)) / 1e6);
  return b;
}

int run_export(cli::Args& a) {
  const std::string weights = a.require("weights");
  const std::string format = a.get("format", "onnx");
  const std::string out = a.require("out");
  const auto imgsz = a.opt("imgsz");
  const std::string precision = a.get("precision", "fp32");
  a.flag("fuse");  // the exported graph is always fused (see docs/deploy.md)
  const bool dynamic_batch = a.flag("dynamic-batch");
  const bool with_nms = a.flag("with-nms");
  const double iou = a.get_double("iou", 0.45), conf = a.get_double("conf", 0.25);
  const int max_det = a.get_int("max-det", 300);
  a.finish();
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

const char* const kUsage = R"(omnidist export --weights CKPT --out FILE [--format onnx|ckpt] [--imgsz N|H,W] [--fuse]
                [--precision fp32|fp16] [--dynamic-batch] [--with-nms [--iou 0.45] [--conf 0.25] [--max-det 300]]
  --format onnx  the fused graph with the decode (boxes px, scores, distance m, camera height),
                 class names / d_max / strides / calibration as metadata (docs/deploy.md);
                 --imgsz defaults to the checkpoint's data.imgsz
  --format ckpt  an inference-only checkpoint (EMA weights, config, names, calibration)
)";
}  // namespace

OD_COMMAND(export, "export a checkpoint: ONNX (OpenCV DNN, TensorRT, ONNX Runtime) or an inference-only checkpoint", kUsage, run_export);
