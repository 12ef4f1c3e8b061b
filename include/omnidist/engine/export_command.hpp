#pragma once
// `omnidist export`: a checkpoint through one row of the exporter's format
// table (export/exporter.hpp: onnx, ckpt, and formats added with
// Exporter::add_format).
#include <optional>
#include <string>

#include "omnidist/export/exporter.hpp"

namespace omnidist::engine {

struct ExportRequest {
  exporter::ExportOptions options;   ///< format, precision, graph options
  std::string weights, out;
  std::optional<std::string> imgsz;  ///< "N" or "H,W" (default: the checkpoint's data.imgsz)
};
/// Checks the format, precision and options before any file is read, then
/// writes `out`; the format's one-line summary.
std::string export_checkpoint(const ExportRequest& r);
/// "  --format NAME  description" for every row of the format table.
std::string export_formats_text();

}  // namespace omnidist::engine
