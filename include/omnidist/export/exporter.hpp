#pragma once
// One entry point for every export format, with a table of the formats
// (Ultralytics' Exporter): each format says which precisions and options it
// takes, and owns its checks and metadata. The checkpoint's model is always
// rebuilt in fp32 (model/checkpoint_model.hpp), whatever precision its saved
// config runs inference in, so the written file does not depend on the CPU
// that exports it: ExportOptions::precision alone decides the file's.
//
//   exporter::ExportOptions o;
//   o.format = "onnx";
//   o.precision = "fp16";
//   auto r = exporter::Exporter(o).run("runs/y7-d/best.ckpt", "y7-d.onnx");
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace omnidist::exporter {

struct ExportOptions {
  std::string format = "onnx";                ///< a name from Exporter::formats()
  std::string precision = "fp32";             ///< one of the format's precisions
  std::optional<std::pair<int, int>> imgsz;   ///< H, W (onnx; default: the checkpoint's data.imgsz)
  bool dynamic_batch = false;                 ///< onnx: a symbolic batch dimension
  bool with_nms = false;                      ///< onnx: NonMaxSuppression in the graph
  double nms_iou = 0.45, nms_conf = 0.25;
  int nms_max_det = 300;
};

struct ExportResult {
  std::string path;
  std::string summary;  ///< one line for the log: what was written and checked
};

struct ExportFormat {
  /// Writes `out` (atomically) from the checkpoint `weights` with options the
  /// Exporter has checked against this format's row.
  using Writer = std::function<ExportResult(const ExportOptions&, const std::string& weights, const std::string& out)>;
  std::string name;
  std::string description;
  std::vector<std::string> precisions;
  bool graph_options = false;  ///< takes imgsz, dynamic_batch and with_nms
  Writer write;
};

class Exporter {
 public:
  /// Checks the format, its precision and its options (omnidist::Error naming the flag).
  explicit Exporter(ExportOptions o);
  /// Writes `out` from the checkpoint `weights` (atomically).
  ExportResult run(const std::string& weights, const std::string& out) const;
  /// The format table: onnx and ckpt, then those added.
  static const std::vector<ExportFormat>& formats();
  /// Adds a row to the table (a program's own format, before any Exporter is
  /// built; not thread-safe). omnidist::Error for a name already there or a
  /// row without a writer.
  static void add_format(ExportFormat f);
  const ExportOptions& options() const { return o_; }

 private:
  ExportOptions o_;
  ExportFormat format_;  ///< a copy: add_format may move the table's rows
};

/// "N or H,W" (also HxW) as (H, W); omnidist::Error naming the text otherwise.
std::pair<int, int> parse_imgsz(const std::string& s);

}  // namespace omnidist::exporter
