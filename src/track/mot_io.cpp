#include "omnidist/track/mot_io.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>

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

/// The score, distance and range-rate columns: a finite score (a detection's
/// in [0, 1]), a distance >= 0 or -1 (unknown), a finite range rate.
void check_values(const std::vector<double>& f, bool ground_truth, bool need_id, const std::string& path, long line_no) {
  if (!ground_truth && f.size() > 6) {
    if (!std::isfinite(f[6])) throw InputError(path, line_no, "malformed MOT line: the score (column 7) is not finite");
    if (!need_id && !(f[6] >= 0 && f[6] <= 1))
      throw InputError(path, line_no, fmt::format("detection score {} (column 7) is not in [0, 1]", f[6]));
  }
  const size_t dc = ground_truth ? 9 : 10;
  if (f.size() > dc && !(f[dc] >= 0 && std::isfinite(f[dc])) && f[dc] != -1)
    throw InputError(path, line_no,
                     fmt::format("distance {} (column {}) must be a number >= 0 m, or -1 for unknown", f[dc], dc + 1));
  if (f.size() > dc + 1 && !std::isfinite(f[dc + 1]))
    throw InputError(path, line_no, fmt::format("range rate (column {}) is not finite", dc + 2));
}

/// One line's box; false for a ground-truth box marked "do not consider".
bool parse_box(const std::vector<double>& f, bool ground_truth, const std::string& path, long line_no, MotBox& b,
               bool need_id = true) {
  if (f.size() < 6)
    throw InputError(path, line_no,
                     fmt::format("malformed MOT line: {} columns, a box needs at least 6 (frame,id,x,y,w,h)", f.size()));
  b.frame = whole_number(f[0], "frame", path, line_no);
  b.id = whole_number(f[1], "id", path, line_no);
  b.line = line_no;
  if (b.frame < 1) throw InputError(path, line_no, fmt::format("frame {}: MOT frames start at 1", b.frame));
  if (b.frame > kMaxFrame)
    throw InputError(path, line_no, fmt::format("frame {}: beyond the {} frames a sequence may have", b.frame, kMaxFrame));
  if (need_id && b.id < 0) throw InputError(path, line_no, fmt::format("id {}: every box needs a track id >= 0", b.id));
  for (int k = 2; k < 6; ++k)
    if (!std::isfinite(f[k])) throw InputError(path, line_no, "malformed MOT line: the box is not finite");
  if (f[4] < 0 || f[5] < 0) throw InputError(path, line_no, "malformed MOT line: negative box width or height");
  for (int k = 2; k < 6; ++k)
    if (std::fabs(f[k]) > kMaxPixels)
      throw InputError(path, line_no, fmt::format("malformed MOT line: box value {} is beyond {:g} px", f[k], kMaxPixels));
  check_values(f, ground_truth, need_id, path, line_no);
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
  // Detections may carry their class index in column 8 (-1: none, read as 0).
  b.cls = !need_id && f.size() > 7 && f[7] >= 0 ? whole_number(f[7], "class (column 8)", path, line_no) : 0;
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
  std::map<std::pair<int, int>, long> seen;  // (frame, id) → line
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
    if (!parse_box(parse_fields(line, path, line_no), ground_truth, path, line_no, b, need_id)) continue;
    if (need_id) {
      const auto [it, fresh] = seen.emplace(std::make_pair(b.frame, b.id), line_no);
      if (!fresh)
        throw InputError(path, line_no, fmt::format("id {} appears twice in frame {} (also on line {})", b.id, b.frame,
                                                    it->second));
    }
    boxes.push_back(b);
  }
  return boxes;
}

SeqInfoValue seqinfo_value(const std::string& ini, const std::string& key) {
  SeqInfoValue out;
  if (!std::filesystem::is_regular_file(ini)) return out;
  out.found = true;
  const std::string text = read_file(ini);
  long no = 0;
  size_t start = 0;
  while (start < text.size()) {
    size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    const std::string_view line = std::string_view(text).substr(start, nl - start);
    start = nl + 1;
    ++no;
    const auto eq = line.find('=');
    if (eq == std::string_view::npos || trim(line.substr(0, eq)) != key) continue;
    out.value = std::string(trim(line.substr(eq + 1)));
    out.line = no;
    return out;
  }
  return out;
}

namespace {
double seqinfo_number(const std::string& ini, const char* key, double lo, double hi, bool whole) {
  const SeqInfoValue v = seqinfo_value(ini, key);
  if (v.line == 0) return 0;
  double x = 0;
  const auto [end, ec] = std::from_chars(v.value.data(), v.value.data() + v.value.size(), x);
  const bool number = !v.value.empty() && ec == std::errc() && end == v.value.data() + v.value.size();
  if (!number || !std::isfinite(x) || x < lo || x > hi || (whole && std::floor(x) != x))
    throw InputError(ini, v.line, fmt::format("{} must be {} in [{:g}, {:g}], got '{}'", key,
                                              whole ? "a whole number" : "a number", lo, hi, v.value));
  return x;
}
}  // namespace

double seqinfo_frame_rate(const std::string& ini) {
  return seqinfo_number(ini, "frameRate", kMinFrameRate, kMaxFrameRate, false);
}

long seqinfo_length(const std::string& ini) {
  return static_cast<long>(seqinfo_number(ini, "seqLength", 1, kMaxFrame, true));
}

void check_frame_rate(double fps, const std::string& what) {
  if (!std::isfinite(fps) || fps < kMinFrameRate || fps > kMaxFrameRate)
    throw Error(fmt::format("{} must be a frame rate in [{:g}, {:g}] frames per second, got {}", what, kMinFrameRate,
                            kMaxFrameRate, fps));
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
