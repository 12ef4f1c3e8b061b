// `omnidist export`; `omnidist export --help` lists the flags declared below, then the formats.
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "omnidist/engine/export_command.hpp"

namespace {

using namespace omnidist;

int run_export(cli::Args& a) {
  engine::ExportRequest r;
  auto& o = r.options;
  bool fuse = false;
  a.option("--weights", r.weights, "checkpoint to export")->required();
  a.option("--out", r.out, "file to write")->required();
  a.option("--format", o.format, "onnx | ckpt");
  a.option("--imgsz", r.imgsz, "N or H,W (onnx; default: the checkpoint's data.imgsz)");
  a.option("--precision", o.precision, "fp32 | fp16 | int8 (onnx: a QDQ graph from the checkpoint's int8 calibration, omnidist quantize); the checkpoint's own precision setting is ignored");
  a.flag("--fuse", fuse, "accepted; the exported graph is always fused (docs/deploy.md)");
  a.flag("--dynamic-batch", o.dynamic_batch, "onnx: a dynamic batch dimension");
  a.flag("--with-nms", o.with_nms, "onnx: NMS inside the graph");
  a.option("--iou", o.nms_iou, "--with-nms: IoU threshold (the range of detect.iou)");
  a.option("--conf", o.nms_conf, "--with-nms: confidence threshold (the range of detect.conf)");
  a.option("--max-det", o.nms_max_det, "--with-nms: detections per image (the range of detect.max_det)");
  a.parse();
  spdlog::info("{}", engine::export_checkpoint(r));
  return 0;
}

const std::string kMore = engine::export_formats_text();
}  // namespace

OD_COMMAND(export, "export a checkpoint: ONNX (OpenCV DNN, TensorRT, ONNX Runtime) or an inference-only checkpoint", kMore, run_export);
