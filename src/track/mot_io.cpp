#include "omnidist/track/mot_io.hpp"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist::track {
namespace {

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t\r") - first + 1);
}

/// The comma-separated numbers of one line; InputError on one that is not a number.
std::vector<double> parse_fields(std::string_view line, const std::string& path, long line_no) {
  std::vector<double> v;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    const std::string_view field = trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start));
    double x = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), x);
    if (field.empty() || ec != std::errc() || end != field.data() + field.size())
      throw InputError(path, line_no,
                       fmt::format("malformed MOT line: column {} '{}' is not a number", v.size() + 1, field));
    v.push_back(x);
    if (comma == std::string_view::npos) return v;
    start = comma + 1;
  }
}

int whole_number(double x, const char* what, const std::string& path, long line_no) {
  if (!(std::floor(x) == x) || std::fabs(x) > 2e9)
    throw InputError(path, line_no, fmt::format("malformed MOT line: {} {} is not an integer", what, x));
  return static_cast<int>(x);
}

/// One line's box; false for a ground-truth box marked "do not consider".
bool parse_box(const std::vector<double>& f, bool ground_truth, const std::string& path, long line_no, MotBox& b,
               bool need_id = true) {
  if (f.size() < 6)
    throw InputError(path, line_no,
                     fmt::format("malformed MOT line: {} columns, a box needs at least 6 (frame,id,x,y,w,h)", f.size()));
  b.frame = whole_number(f[0], "frame", path, line_no);
  b.id = whole_number(f[1], "id", path, line_no);
  if (b.frame < 1) throw InputError(path, line_no, fmt::format("frame {}: MOT frames start at 1", b.frame));
  if (need_id && b.id < 0) throw InputError(path, line_no, fmt::format("id {}: every box needs a track id >= 0", b.id));
  for (int k = 2; k < 6; ++k)
    if (!std::isfinite(f[k])) throw InputError(path, line_no, "malformed MOT line: the box is not finite");
  if (f[4] < 0 || f[5] < 0) throw InputError(path, line_no, "malformed MOT line: negative box width or height");
  b.x = static_cast<float>(f[2]);
  b.y = static_cast<float>(f[3]);
  b.w = static_cast<float>(f[4]);
  b.h = static_cast<float>(f[5]);
  auto at = [&](size_t k, double otherwise) { return k < f.size() ? f[k] : otherwise; };
  const size_t distance_col = ground_truth ? 9 : 10;
  b.distance = static_cast<float>(at(distance_col, -1.0));
  b.range_rate = static_cast<float>(at(distance_col + 1, NAN));
  if (ground_truth) {
    b.score = 1;
    b.cls = f.size() > 7 ? whole_number(f[7], "class", path, line_no) : 0;
    return at(6, 1.0) != 0;
  }
  b.score = static_cast<float>(at(6, 1.0));
  b.cls = 0;
  return true;
}

}  // namespace

std::vector<MotBox> read_mot_file(const std::string& path, bool ground_truth) {
  return read_mot_lines(path, ground_truth, /*need_id=*/true);
}

std::vector<MotBox> read_mot_detections(const std::string& path) {
  return read_mot_lines(path, /*ground_truth=*/false, /*need_id=*/false);
}

std::vector<MotBox> read_mot_lines(const std::string& path, bool ground_truth, bool need_id) {
  const std::string text = read_file(path);
  std::vector<MotBox> boxes;
  long line_no = 0;
  size_t start = 0;
  while (start < text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    const std::string_view line = trim(std::string_view(text).substr(start, nl - start));
    start = nl + 1;
    ++line_no;
    if (line.empty()) continue;
    MotBox b;
    if (parse_box(parse_fields(line, path, line_no), ground_truth, path, line_no, b, need_id)) boxes.push_back(b);
  }
  return boxes;
}

void write_mot_file(const std::string& path, const std::vector<MotBox>& boxes, bool ground_truth) {
  std::string out;
  for (const MotBox& b : boxes) {
    OD_CHECK(b.frame >= 1 && b.id >= 0, path, ": a MOT box needs frame >= 1 and id >= 0, got frame ", b.frame, " id ",
             b.id);
    fmt::format_to(std::back_inserter(out), "{},{},{},{},{},{},", b.frame, b.id, b.x, b.y, b.w, b.h);
    if (ground_truth)
      fmt::format_to(std::back_inserter(out), "1,{},1,{}", b.cls, b.distance);
    else
      fmt::format_to(std::back_inserter(out), "{},-1,-1,-1,{}", b.score, b.distance);
    if (std::isfinite(b.range_rate)) fmt::format_to(std::back_inserter(out), ",{}", b.range_rate);
    out += '\n';
  }
  write_file_atomic(path, out);
}

}  // namespace omnidist::track
