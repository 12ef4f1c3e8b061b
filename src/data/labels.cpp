#include "omnidist/data/labels.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {
namespace {

// Splits a line into numbers; false, with the reason in `bad`, when a token
// is not a number or not a finite float32 value.
bool parse_numbers(const std::string& line, std::vector<double>& out, std::string& bad) {
  out.clear();
  std::istringstream is(line);
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0') {
      bad = "not a number: '" + tok + "'";
      return false;
    }
    // Values are stored as float32: 1e308 is finite in double but inf there.
    if (!std::isfinite(v) || !std::isfinite(static_cast<float>(v))) {
      bad = std::isfinite(v) ? "'" + tok + "' is beyond the range of float32 (|x| < 3.4e38)"
                             : "not a finite number: '" + tok + "'";
      return false;
    }
    out.push_back(v);
  }
  return true;
}

bool blank(const std::string& line) {
  return line.find_first_not_of(" \t\r") == std::string::npos;
}

// Reports a problem: throws without diagnostics, else records it.
void report(Diagnostics* diag, const std::string& file, long line, const std::string& msg) {
  if (!diag) throw InputError(file, line, msg);
  diag->warn(file, line, msg + " (image skipped)");
}

std::string num(double v) { return fmt::format("{:.6g}", v); }

// Walks the lines of a label-style file: `row(numbers, fail)` for each line
// (numbers empty for a blank line); a line that is not all numbers is
// reported here. `fail(msg)` reports a problem at the current line. Returns
// false when any problem was reported.
using Fail = std::function<void(const std::string&)>;
bool for_each_row(const std::string& text, const std::string& file, Diagnostics* diag,
                  const std::function<void(const std::vector<double>&, const Fail&)>& row) {
  std::istringstream in(text);
  std::string line, bad;
  std::vector<double> v;
  bool ok = true;
  long n = 0;
  const Fail fail = [&](const std::string& msg) {
    report(diag, file, n, msg);
    ok = false;
  };
  while (std::getline(in, line)) {
    ++n;
    if (n > kMaxObjects) {
      fail("more than " + std::to_string(kMaxObjects) + " lines (objects of one image); the rest is not read");
      break;
    }
    if (blank(line)) {
      row({}, fail);
    } else if (!parse_numbers(line, v, bad)) {
      fail(bad);
    } else {
      row(v, fail);
    }
  }
  return ok;
}

std::string read_text(const std::string& path) { return read_file(path); }

void write_text(const std::string& path, const std::string& text) {
  auto parent = fs::path(path).parent_path();
  if (!parent.empty()) make_dirs(parent.string());
  write_file_atomic(path, text);
}

}  // namespace

std::optional<std::vector<Object>> parse_labels(const std::string& text, const std::string& file,
                                                cv::Size size, Diagnostics* diag,
                                                int num_classes) {
  OD_CHECK(size.width > 0 && size.height > 0, file, ": image size unknown for labels");
  std::vector<Object> objects;
  bool ok = for_each_row(text, file, diag, [&](const std::vector<double>& v, const Fail& fail) {
    if (v.empty()) return;
    if (v.size() != 5 && v.size() != 6)
      return fail("expected `class cx cy w h distance`, got " + std::to_string(v.size()) + " values");
    // Also within int: a class id of 5e9 must not reach the cast below (UB).
    if (v[0] < 0 || v[0] != std::floor(v[0]) || v[0] > kMaxClassId)
      return fail("class must be an integer in [0, " + std::to_string(kMaxClassId) + "], got " + num(v[0]));
    if (num_classes > 0 && v[0] >= num_classes)
      return fail("class " + num(v[0]) + " beyond the " + std::to_string(num_classes) +
                  " class names of the dataset");
    double cx = v[1], cy = v[2], w = v[3], h = v[4];
    double d = v.size() == 6 ? v[5] : kUnknownDistance;
    if (w <= 0 || h <= 0) return fail("box width and height must be > 0, got " + num(w) + " x " + num(h));
    double x0 = cx - w / 2, y0 = cy - h / 2, x1 = cx + w / 2, y1 = cy + h / 2;
    const double t = kBoxTolerance;
    if (x0 < -t || y0 < -t || x1 > 1 + t || y1 > 1 + t)
      return fail("box outside the image: cx " + num(cx) + " cy " + num(cy) + " w " + num(w) + " h " +
                  num(h) + " (normalised)");
    if (d < 0 && d != kUnknownDistance) return fail("negative distance " + num(d) + " (use -1 for unknown)");
    if (d > kMaxDistance) return fail("distance " + num(d) + " m beyond " + num(kMaxDistance) + " m (a unit error?)");
    x0 = std::max(0.0, x0), y0 = std::max(0.0, y0);
    x1 = std::min(1.0, x1), y1 = std::min(1.0, y1);
    Object o;
    o.cls = static_cast<int>(v[0]);
    o.box = cv::Rect2f(float(x0 * size.width), float(y0 * size.height),
                       float((x1 - x0) * size.width), float((y1 - y0) * size.height));
    o.distance = static_cast<float>(d);
    objects.push_back(std::move(o));
  });
  if (!ok) return std::nullopt;
  return objects;
}

std::optional<std::vector<Object>> read_labels(const std::string& path, cv::Size size,
                                               Diagnostics* diag, int num_classes) {
  if (!fs::exists(path)) return std::vector<Object>{};
  return parse_labels(read_text(path), path, size, diag, num_classes);
}

std::string format_labels(const std::vector<Object>& objects, cv::Size size) {
  std::string out;
  const double W = size.width, H = size.height;
  for (const auto& o : objects) {
    // Clipped to the image: the file format has no meaning for the outside.
    double x0 = std::clamp(double(o.box.x), 0.0, W), y0 = std::clamp(double(o.box.y), 0.0, H);
    double x1 = std::clamp(double(o.box.x) + o.box.width, 0.0, W);
    double y1 = std::clamp(double(o.box.y) + o.box.height, 0.0, H);
    out += std::to_string(o.cls) + " " + num((x0 + x1) / 2 / W) + " " + num((y0 + y1) / 2 / H) +
           " " + num((x1 - x0) / W) + " " + num((y1 - y0) / H) + " " + num(o.distance) + "\n";
  }
  return out;
}

void write_labels(const std::string& path, const std::vector<Object>& objects, cv::Size size) {
  write_text(path, format_labels(objects, size));
}

bool parse_polygons(const std::string& text, const std::string& file, cv::Size size,
                    std::vector<Object>& objects, Diagnostics* diag) {
  std::vector<std::vector<cv::Point2f>> polys;
  const double t = kBoxTolerance;
  bool ok = for_each_row(text, file, diag, [&](const std::vector<double>& v, const Fail& fail) {
    auto& p = polys.emplace_back();  // line k = object k; a blank line = no polygon
    if (v.empty()) return;
    if (v.size() % 2 != 0 || v.size() < 6)
      return fail("a polygon needs an even number (>= 6) of coordinates, got " + std::to_string(v.size()));
    for (size_t i = 0; i < v.size(); i += 2) {
      if (v[i] < -t || v[i] > 1 + t || v[i + 1] < -t || v[i + 1] > 1 + t)
        return fail("polygon point outside the image: " + num(v[i]) + " " + num(v[i + 1]));
      double x = std::clamp(v[i], 0.0, 1.0), y = std::clamp(v[i + 1], 0.0, 1.0);
      p.emplace_back(float(x * size.width), float(y * size.height));
    }
  });
  // Trailing blank lines from the writer are not extra objects.
  while (!polys.empty() && polys.back().empty() && polys.size() > objects.size()) polys.pop_back();
  if (ok && polys.size() > objects.size()) {
    report(diag, file, long(objects.size()) + 1,
           std::to_string(polys.size()) + " polygons for " + std::to_string(objects.size()) +
               " objects in the label file");
    ok = false;
  }
  if (!ok) return false;
  for (size_t i = 0; i < polys.size(); ++i) objects[i].polygon = std::move(polys[i]);
  return true;
}

bool read_polygons(const std::string& path, cv::Size size, std::vector<Object>& objects,
                   Diagnostics* diag) {
  if (!fs::exists(path)) return true;
  return parse_polygons(read_text(path), path, size, objects, diag);
}

std::string format_polygons(const std::vector<Object>& objects, cv::Size size) {
  std::string out;
  for (const auto& o : objects) {
    // A silhouette outline needs 3 points; a degenerate one (a 1–2 px sliver)
    // is written as "no polygon" (empty line), which the reader accepts.
    if (o.polygon.size() < 3) {
      out += '\n';
      continue;
    }
    for (size_t i = 0; i < o.polygon.size(); ++i) {
      if (i) out += ' ';
      out += num(o.polygon[i].x / double(size.width)) + " " +
             num(o.polygon[i].y / double(size.height));
    }
    out += '\n';
  }
  return out;
}

void write_polygons(const std::string& path, const std::vector<Object>& objects, cv::Size size) {
  write_text(path, format_polygons(objects, size));
}

cv::Rect2f polygon_bounds(const std::vector<cv::Point2f>& p) {
  if (p.empty()) return {};
  float x0 = p[0].x, y0 = p[0].y, x1 = x0, y1 = y0;
  for (const auto& q : p) {
    x0 = std::min(x0, q.x), y0 = std::min(y0, q.y);
    x1 = std::max(x1, q.x), y1 = std::max(y1, q.y);
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

}  // namespace omnidist::data
