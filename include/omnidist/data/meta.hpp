#pragma once
// meta/<split>.csv: per-image facts that are not boxes.
//   image,camera_height,condition
//   000001.jpg,3.5,steady
// Columns are found by header name (any order, extra columns ignored);
// `image` may be a file name or a stem; an empty camera_height means unknown.
#include <map>
#include <string>
#include <vector>

#include "omnidist/data/diagnostics.hpp"

namespace omnidist::data {

struct MetaRow {
  std::string image;
  float camera_height = -1;
  std::string condition;
};

/// Rows keyed by image stem. A missing file gives an empty map; malformed
/// rows are recorded in `diag` (or thrown as InputError without one) and skipped.
std::map<std::string, MetaRow> read_meta(const std::string& path, Diagnostics* diag = nullptr);
std::map<std::string, MetaRow> parse_meta(const std::string& text, const std::string& file,
                                          Diagnostics* diag = nullptr);
std::string format_meta(const std::vector<MetaRow>& rows);
void write_meta(const std::string& path, const std::vector<MetaRow>& rows);

}  // namespace omnidist::data
