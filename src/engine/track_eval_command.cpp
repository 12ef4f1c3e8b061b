#include "omnidist/engine/track_eval_command.hpp"

#include <fmt/format.h>
#include <fmt/printf.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <vector>

#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/track/track_eval.hpp"

namespace omnidist::engine {

namespace {

namespace fs = std::filesystem;

std::vector<double> parse_edges(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    try {
      v.push_back(std::stod(tok));
    } catch (const std::exception&) {
      throw Error("--bins: '" + tok + "' is not a number (give edges in metres, e.g. 0,4,8,12)");
    }
    if (v.size() > 1 && !(v.back() > v[v.size() - 2])) throw Error("--bins: edges must increase");
  }
  return v;
}

std::string cell(double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "–"; }

// Per class of the ground truth and per bin: tracked | per-frame Abs.Err (pairs), range-rate error.
std::string class_lines(const track::TrackEvalResult& r) {
  std::string s;
  for (const auto& c : r.classes) {
    s += fmt::sprintf("class %d: tracked %s m, per-frame %s m (n %ld), range rate %s m/s\n", c.cls,
                cell(c.tracked.abs_err()).c_str(), cell(c.per_frame.abs_err()).c_str(), c.tracked.n,
                cell(c.rate.abs_err()).c_str());
    for (const auto& b : c.bins)
      if (b.tracked.n)
        s += fmt::sprintf("  %g–%g m: tracked %s m, per-frame %s m (n %ld), range rate %s m/s\n", b.lo, b.hi,
                    cell(b.tracked.abs_err()).c_str(), cell(b.per_frame.abs_err()).c_str(), b.tracked.n,
                    cell(b.rate.abs_err()).c_str());
  }
  return s;
}

// The overall rows: MOT metrics, distance errors, bins, range rate.
std::string summary_lines(const track::TrackEvalResult& r) {
  const auto& m = r.mot;
  std::string s = fmt::sprintf("MOTA %s  IDF1 %s  HOTA %s (DetA %s, AssA %s)  ID switches %ld  TP %ld FP %ld FN %ld\n",
                               cell(m.clear.mota), cell(m.identity.idf1), cell(m.hota.hota), cell(m.hota.deta),
                               cell(m.hota.assa), m.clear.idsw, m.clear.tp, m.clear.fp, m.clear.fn);
  s += fmt::sprintf("distance on %ld pairs with a per-frame distance: tracked Abs.Err %s m  W.Err %s | per-frame "
                    "Abs.Err %s m  W.Err %s\n",
                    r.tracked.n, cell(r.tracked.abs_err()), cell(r.tracked.w_err()), cell(r.per_frame.abs_err()),
                    cell(r.per_frame.w_err()));
  for (const auto& b : r.bins)
    s += fmt::sprintf("  %g–%g m: tracked %s m, per-frame %s m (n %ld)\n", b.lo, b.hi, cell(b.tracked.abs_err()),
                      cell(b.per_frame.abs_err()), b.tracked.n);
  s += fmt::sprintf("range rate Abs.Err %s m/s (n %ld)\n", cell(r.rate_abs_err()), r.rate_n);
  return s;
}

}  // namespace

TrackEvalOutcome evaluate_tracks(const TrackEvalRequest& req) {
  const auto r = track::evaluate_track_files(req.gt, req.tracks, parse_edges(req.bins), req.iou);
  TrackEvalOutcome o;
  o.metrics_path = req.out;
  if (o.metrics_path.empty())
    o.metrics_path = ((fs::is_directory(req.tracks) ? fs::path(req.tracks) : fs::path(req.tracks).parent_path()) /
                      "metrics.json").string();
  write_json_file(o.metrics_path, r.to_json());
  o.text = summary_lines(r) + class_lines(r);
  o.text += fmt::sprintf("passing objects %ld: range rate Abs.Err %s m/s (n %ld), time to closest approach Abs.Err %s s "
                         "(n %ld)\n",
                         r.passing_objects, cell(r.passing_rate.abs_err()), r.passing_rate.n, cell(r.tcpa.abs_err()),
                         r.tcpa.n);
  return o;
}

}  // namespace omnidist::engine
