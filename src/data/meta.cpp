#include "omnidist/data/meta.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {
namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  for (auto& s : out) {
    auto a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
    s = a == std::string::npos ? "" : s.substr(a, b - a + 1);
  }
  return out;
}

std::string stem_of(const std::string& image) { return fs::path(image).stem().string(); }

}  // namespace

std::map<std::string, MetaRow> parse_meta(const std::string& text, const std::string& file,
                                          Diagnostics* diag) {
  auto report = [&](long line, const std::string& msg) {
    if (!diag) throw InputError(file, line, msg);
    diag->warn(file, line, msg);
  };
  std::map<std::string, MetaRow> rows;
  std::istringstream in(text);
  std::string line;
  long n = 0;
  int ci = -1, ch = -1, cc = -1;
  size_t ncols = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    auto cols = split_csv(line);
    if (ci < 0) {  // header
      for (size_t k = 0; k < cols.size(); ++k) {
        if (cols[k] == "image") ci = int(k);
        if (cols[k] == "camera_height") ch = int(k);
        if (cols[k] == "condition") cc = int(k);
      }
      ncols = cols.size();
      if (ci < 0) {
        report(n, "header must name an `image` column (image,camera_height,condition)");
        return rows;
      }
      continue;
    }
    if (cols.size() != ncols) {
      report(n, "expected " + std::to_string(ncols) + " columns, got " + std::to_string(cols.size()));
      continue;
    }
    MetaRow r;
    r.image = cols[size_t(ci)];
    if (r.image.empty()) {
      report(n, "empty image name");
      continue;
    }
    if (ch >= 0 && !cols[size_t(ch)].empty()) {
      const std::string& s = cols[size_t(ch)];
      char* end = nullptr;
      double v = std::strtod(s.c_str(), &end);
      if (end == s.c_str() || *end != '\0' || !std::isfinite(v) || (v < 0 && v != -1)) {
        report(n, "camera_height must be a number >= 0 (or -1/empty for unknown), got '" + s + "'");
        continue;
      }
      r.camera_height = float(v);
    }
    if (cc >= 0) r.condition = cols[size_t(cc)];
    auto stem = stem_of(r.image);
    if (rows.count(stem)) report(n, "duplicate row for image '" + stem + "' (the later one wins)");
    rows[stem] = r;
  }
  return rows;
}

std::map<std::string, MetaRow> read_meta(const std::string& path, Diagnostics* diag) {
  if (!fs::exists(path)) return {};
  return parse_meta(read_file(path), path, diag);
}

std::string format_meta(const std::vector<MetaRow>& rows) {
  std::string out = "image,camera_height,condition\n";
  for (const auto& r : rows) {
    out += fmt::format("{},{:.6g},{}\n", r.image, r.camera_height, r.condition);
  }
  return out;
}

void write_meta(const std::string& path, const std::vector<MetaRow>& rows) {
  auto parent = fs::path(path).parent_path();
  if (!parent.empty()) make_dirs(parent.string());
  write_file_atomic(path, format_meta(rows));
}

}  // namespace omnidist::data
