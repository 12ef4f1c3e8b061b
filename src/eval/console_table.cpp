#include "omnidist/eval/console_table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace omnidist::eval {

namespace {

const char* kDash = "\xE2\x80\x93";  // en dash, UTF-8

// Right-aligned in `w` display columns (the dash is 3 bytes, 1 column).
std::string pad(const std::string& s, int w, bool left = false) {
  int cols = 0;
  for (unsigned char c : s) cols += (c & 0xC0) != 0x80;
  const std::string sp(size_t(std::max(0, w - cols)), ' ');
  return left ? s + sp : sp + s;
}

}  // namespace

std::string cell(double v, int prec) {
  if (!std::isfinite(v)) return kDash;
  return fmt::format("{:.{}f}", v, prec);
}

namespace {
std::string without_last_newline(std::string s) {
  if (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}
}  // namespace

std::string summary_table(const Metrics& all, const std::map<std::string, Metrics>& groups) {
  std::ostringstream os;
  os << pad("", 12, true) << pad("P", 8) << pad("R", 8) << pad("mAP@.5", 9) << pad("mAP@.5:.95", 12)
     << pad("Abs.Err(m)", 12) << pad("W.Err", 8) << pad("CW.Abs(m)", 11) << pad("matched", 9) << "\n";
  auto row = [&](const std::string& name, const Metrics& m) {
    os << pad(name, 12, true) << pad(cell(m.precision, 3), 8) << pad(cell(m.recall, 3), 8)
       << pad(cell(m.map50, 3), 9) << pad(cell(m.map50_95, 3), 12)
       << pad(cell(m.distance.abs_err, kAbsErrDecimals), 12) << pad(cell(m.distance.w_err, kWErrDecimals), 8)
       << pad(cell(m.distance.cw_abs_err, kAbsErrDecimals), 11) << pad(std::to_string(m.distance.n_matched), 9)
       << "\n";
  };
  row("all", all);
  for (const auto& [g, gm] : groups) row(g, gm);
  return without_last_newline(os.str());
}

std::string bin_table(const Metrics& m) {
  std::ostringstream os;
  os << pad("bin (m)", 12, true) << pad("Abs.Err(m)", 12) << pad("W.Err", 8) << pad("CW.Abs(m)", 11)
     << pad("matched", 9) << pad("Labels", 8) << "\n";
  for (const auto& b : m.per_bin)
    os << pad(b.label, 12, true) << pad(cell(b.distance.abs_err, kAbsErrDecimals), 12)
       << pad(cell(b.distance.w_err, kWErrDecimals), 8) << pad(cell(b.distance.cw_abs_err, kAbsErrDecimals), 11)
       << pad(std::to_string(b.distance.n_matched), 9) << pad(std::to_string(b.distance.n_gt), 8) << "\n";
  return without_last_newline(os.str());
}

std::string class_table(const Metrics& m) {
  std::ostringstream os;
  auto row = [&](const std::string& name, long images, long labels, double p, double r, double m50, double m5095,
                 double abs_err, double w_err) {
    os << pad(name, 16, true) << pad(images >= 0 ? std::to_string(images) : kDash, 8)
       << pad(std::to_string(labels), 8) << pad(cell(p, 3), 8) << pad(cell(r, 3), 8) << pad(cell(m50, 3), 9)
       << pad(cell(m5095, 3), 12) << pad(cell(abs_err, kAbsErrDecimals), 12) << pad(cell(w_err, kWErrDecimals), 8) << "\n";
  };
  os << pad("Class", 16, true) << pad("Images", 8) << pad("Labels", 8) << pad("P", 8) << pad("R", 8)
     << pad("mAP@.5", 9) << pad("mAP@.5:.95", 12) << pad("Abs.Err(m)", 12) << pad("W.Err", 8) << "\n";
  row("all", m.n_images, m.n_gt, m.precision, m.recall, m.map50, m.map50_95, m.distance.abs_err, m.distance.w_err);
  if (m.per_class.size() > 1)
    for (const auto& c : m.per_class) {
      if (!c.scored && c.n_pred == 0) continue;  // neither labels nor predictions: nothing to say
      const double nan = NAN;
      row(c.name, c.n_images, c.n_gt, c.scored ? c.precision : nan, c.scored ? c.recall : nan, c.scored ? c.map50 : nan,
          c.scored ? c.map50_95 : nan, c.distance.abs_err, c.distance.w_err);
    }
  std::string s = os.str();
  if (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}

const std::vector<EpochColumn>& epoch_columns() {
  static const std::vector<EpochColumn> c = {
      {"train/box", "box", 8, 4},         {"train/obj", "obj", 8, 4},
      {"train/cls", "cls", 8, 4},         {"train/dist", "dist", 8, 4},
      {"train/height", "height", 8, 4},   {"val/total", "val_loss", 9, 4},
      {"metrics/precision", "P", 7, 3},   {"metrics/recall", "R", 7, 3},
      {"metrics/map50", "mAP@.5", 8, 3},  {"metrics/map50_95", "mAP@.5:.95", 11, 3},
      {"metrics/abs_err", "Abs.Err(m)", 11, kAbsErrDecimals}, {"metrics/w_err", "W.Err", 8, kWErrDecimals},
      {"fitness", "fitness", 8, 3},       {"time_s", "time(s)", 8, 1},
  };
  return c;
}

std::string epoch_header() {
  std::string s = pad("Epoch", 9, true);
  for (const auto& c : epoch_columns()) s += pad(c.header, c.width);
  return s;
}

std::string epoch_row(const std::vector<std::pair<std::string, double>>& row, const std::string& epoch_text) {
  std::string s = pad(epoch_text, 9, true);
  for (const auto& c : epoch_columns()) {
    double v = NAN;
    for (const auto& kv : row)
      if (kv.first == c.key) v = kv.second;
    s += pad(cell(v, c.prec), c.width);
  }
  return s;
}

}  // namespace omnidist::eval
