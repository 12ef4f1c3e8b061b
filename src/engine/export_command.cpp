#include "omnidist/engine/export_command.hpp"

#include <algorithm>

namespace omnidist::engine {

std::string export_checkpoint(const ExportRequest& r) {
  exporter::ExportOptions o = r.options;
  if (r.imgsz) o.imgsz = exporter::parse_imgsz(*r.imgsz);
  const exporter::Exporter ex(o);  // checks format, precision and options before any file is read
  return ex.run(r.weights, r.out).summary;
}

std::string export_formats_text() {
  std::string s = "\n";
  for (const auto& f : exporter::Exporter::formats())
    s += "  --format " + f.name + std::string(6 - std::min<size_t>(f.name.size(), 5), ' ') + f.description + "\n";
  return s;
}

}  // namespace omnidist::engine
