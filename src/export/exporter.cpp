#include "omnidist/export/exporter.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/checkpoint_model.hpp"
#include "omnidist/model/checkpoint_slim.hpp"
#include "omnidist/model/int8_model.hpp"

namespace omnidist::exporter {
namespace fs = std::filesystem;

namespace {

std::string size_mb(const std::string& path) { return fmt::format("{:.1f} MB", double(fs::file_size(path)) / 1e6); }

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

// "detections [1,6300,8], camera_height [1,1]"
std::string describe_outputs(const OnnxCheckReport& rep) {
  std::vector<std::string> outs;
  for (const auto& n : rep.outputs) {
    std::vector<std::string> dims;
    for (const auto d : rep.shapes.at(n)) dims.push_back(d < 0 ? "?" : std::to_string(d));
    outs.push_back(n + " [" + join(dims, ",") + "]");
  }
  return join(outs, ", ");
}

ExportResult write_ckpt(const ExportOptions& eo, const std::string& weights, const std::string& out) {
  const model::Checkpoint ckpt = model::load_checkpoint(weights);  // refuses files of another format
  model::save_checkpoint(out, model::inference_checkpoint(ckpt, eo.precision == "fp16"));
  return {out, fmt::format("{} ({}) → inference-only {} ({}, {} weights)", weights, size_mb(weights), out,
                           size_mb(out), eo.precision)};
}

// The QDQ graph's scales: the checkpoint's int8 calibration (omnidist
// quantize), checked against the model as int8 inference checks it.
void set_int8(OnnxExportOptions& o, const model::Checkpoint& ckpt, const model::CheckpointModel& cm,
              const std::string& weights) {
  auto it = ckpt.strings.find(model::kInt8CalibrationKey);
  if (it == ckpt.strings.end())
    throw InputError(weights, 0, "export --precision int8: the checkpoint holds no int8 calibration; run "
                                 "`omnidist quantize --weights " + weights + "` first");
  const auto cal = model::Int8Calibration::from_json(it->second, weights);
  auto copy = std::dynamic_pointer_cast<model::YoloImpl>(cm.model->clone());
  copy->fuse();
  model::apply_int8(*copy, cal, weights);
  o.int8_input_scales = cal.input_scales;
  o.opset = std::max(o.opset, 13);
}

ExportResult write_onnx_file(const ExportOptions& eo, const std::string& weights, const std::string& out) {
  const model::Checkpoint ckpt = model::load_checkpoint(weights);
  // fp32 as stored: the saved config's inference precision is not applied.
  const auto cm = model::rebuild_checkpoint_model(ckpt, weights);
  OnnxExportOptions o;
  std::tie(o.imgsz_h, o.imgsz_w) = eo.imgsz ? *eo.imgsz : std::pair{cm.cfg.get<int>("data.imgsz"), cm.cfg.get<int>("data.imgsz")};
  o.fp16 = eo.precision == "fp16";
  if (eo.precision == "int8") set_int8(o, ckpt, cm, weights);
  o.dynamic_batch = eo.dynamic_batch;
  o.with_nms = eo.with_nms;
  o.nms_iou = eo.nms_iou, o.nms_conf = eo.nms_conf, o.nms_max_det = eo.nms_max_det;
  o.metadata["names"] = model::join_names(cm.names);
  for (const char* k : {model::kCalibrationKey, model::kCalibrationFileKey, model::kDistanceCalibrationKey,
                        model::kInt8CalibrationKey})
    if (auto it = ckpt.strings.find(k); it != ckpt.strings.end()) o.metadata[k] = it->second;
  o.metadata["source_checkpoint"] = fs::path(weights).filename().string();
  o.metadata["epoch"] = std::to_string(ckpt.epoch);
  write_onnx(out, *cm.model, o);  // checker + shape inference before writing
  const auto rep = check_onnx_file(out);
  return {out, fmt::format("{} → {} ({}, opset {}, {}): checker and shape inference passed; outputs {}", weights, out,
                           size_mb(out), rep.opset, eo.precision, describe_outputs(rep))};
}

std::vector<ExportFormat>& format_table() {
  static std::vector<ExportFormat> t = {
      {"onnx",
       "the fused graph with the decode (boxes px, scores, distance m, camera height); class names, d_max, "
       "strides and calibration as metadata (docs/deploy.md)",
       {"fp32", "fp16", "int8"}, true, write_onnx_file},
      {"ckpt", "an inference-only checkpoint (EMA weights, config, names, calibration)", {"fp32", "fp16"}, false,
       write_ckpt},
  };
  return t;
}

}  // namespace

// "a", "a or b", "a, b or c".
static std::string one_of(const std::vector<std::string>& v) {
  if (v.size() <= 1) return v.empty() ? "" : v[0];
  return join(std::vector<std::string>(v.begin(), v.end() - 1), ", ") + " or " + v.back();
}

std::pair<int, int> parse_imgsz(const std::string& s) {
  try {
    const auto c = s.find_first_of(",x");
    const int h = std::stoi(s.substr(0, c));
    const int w = c == std::string::npos ? h : std::stoi(s.substr(c + 1));
    if (h > 0 && w > 0) return {h, w};
  } catch (const std::exception&) {
  }
  throw Error("export: --imgsz expects N or H,W (positive), got '" + s + "'");
}

const std::vector<ExportFormat>& Exporter::formats() { return format_table(); }

void Exporter::add_format(ExportFormat f) {
  if (!f.write) throw Error("export: format '" + f.name + "' has no writer");
  for (const auto& g : format_table())
    if (g.name == f.name) throw Error("export: format '" + f.name + "' is already in the table");
  format_table().push_back(std::move(f));
}

Exporter::Exporter(ExportOptions o) : o_(std::move(o)) {
  std::vector<std::string> names;
  const ExportFormat* found = nullptr;
  for (const auto& f : formats()) {
    names.push_back(f.name);
    if (f.name == o_.format) found = &f;
  }
  if (!found) throw Error("export: --format must be one of " + join(names, ", ") + ", not '" + o_.format + "'");
  format_ = *found;
  const auto& ps = format_.precisions;
  if (std::find(ps.begin(), ps.end(), o_.precision) == ps.end())
    throw Error("export --format " + o_.format + ": --precision must be " + one_of(ps) + ", not '" +
                o_.precision + "'");
  if (!format_.graph_options && (o_.imgsz || o_.dynamic_batch || o_.with_nms))
    throw Error("export --format " + o_.format + ": --imgsz, --dynamic-batch and --with-nms are ONNX options");
  // The graph's NMS is detect's: the same rules as those keys.
  check_range("detect.iou", o_.nms_iou);
  check_range("detect.conf", o_.nms_conf);
  check_range("detect.max_det", o_.nms_max_det);
}

ExportResult Exporter::run(const std::string& weights, const std::string& out) const {
  return format_.write(o_, weights, out);
}

}  // namespace omnidist::exporter
