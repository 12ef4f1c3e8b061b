// `omnidist eval-track`; `omnidist eval-track --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "cli.hpp"
#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/track/track_eval.hpp"

namespace {

using namespace omnidist;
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
void print_classes(const track::TrackEvalResult& r) {
  for (const auto& c : r.classes) {
    std::printf("class %d: tracked %s m, per-frame %s m (n %ld), range rate %s m/s\n", c.cls,
                cell(c.tracked.abs_err()).c_str(), cell(c.per_frame.abs_err()).c_str(), c.tracked.n,
                cell(c.rate.abs_err()).c_str());
    for (const auto& b : c.bins)
      if (b.tracked.n)
        std::printf("  %g–%g m: tracked %s m, per-frame %s m (n %ld), range rate %s m/s\n", b.lo, b.hi,
                    cell(b.tracked.abs_err()).c_str(), cell(b.per_frame.abs_err()).c_str(), b.tracked.n,
                    cell(b.rate.abs_err()).c_str());
  }
}

int run_eval_track(cli::Args& a) {
  std::string gt, tracks, out, bins;
  double iou = 0.5;
  a.option("--gt", gt, "ground truth: a MOTChallenge sequence folder (gt/gt.txt) or the file")->required();
  a.option("--tracks", tracks, "a track run folder (tracks.txt, tracks.jsonl) or a MOT file")->required();
  a.option("--out", out, "metrics file (default: metrics.json in the tracks' folder)");
  a.option("--bins", bins, "distance-bin edges in metres, e.g. 0,4,8,12");
  a.option("--iou", iou, "IoU a track needs with a ground-truth box to match it (MOT metrics and distances)");
  a.parse();
  const auto r = track::evaluate_track_files(gt, tracks, parse_edges(bins), iou);
  if (out.empty())
    out = ((fs::is_directory(tracks) ? fs::path(tracks) : fs::path(tracks).parent_path()) / "metrics.json").string();
  write_json_file(out, r.to_json());
  const auto& m = r.mot;
  std::printf("MOTA %s  IDF1 %s  HOTA %s (DetA %s, AssA %s)  ID switches %ld  TP %ld FP %ld FN %ld\n",
              cell(m.clear.mota).c_str(), cell(m.identity.idf1).c_str(), cell(m.hota.hota).c_str(),
              cell(m.hota.deta).c_str(), cell(m.hota.assa).c_str(), m.clear.idsw, m.clear.tp, m.clear.fp, m.clear.fn);
  std::printf("distance on %ld pairs with a per-frame distance: tracked Abs.Err %s m  W.Err %s | per-frame Abs.Err %s m  "
              "W.Err %s\n",
              r.tracked.n, cell(r.tracked.abs_err()).c_str(), cell(r.tracked.w_err()).c_str(),
              cell(r.per_frame.abs_err()).c_str(), cell(r.per_frame.w_err()).c_str());
  for (const auto& b : r.bins)
    std::printf("  %g–%g m: tracked %s m, per-frame %s m (n %ld)\n", b.lo, b.hi, cell(b.tracked.abs_err()).c_str(),
                cell(b.per_frame.abs_err()).c_str(), b.tracked.n);
  std::printf("range rate Abs.Err %s m/s (n %ld)\n", cell(r.rate_abs_err()).c_str(), r.rate_n);
  print_classes(r);
  std::printf("passing objects %ld: range rate Abs.Err %s m/s (n %ld), time to closest approach Abs.Err %s s (n %ld)\n",
              r.passing_objects, cell(r.passing_rate.abs_err()).c_str(), r.passing_rate.n, cell(r.tcpa.abs_err()).c_str(),
              r.tcpa.n);
  spdlog::info("wrote {}", out);
  return 0;
}

const char* const kMore = R"(
MOTA, IDF1 and HOTA by TrackEval's definitions, ID switches, and the
distance errors of the tracked range against each frame's own estimate on
the same matched pairs (those with a per-frame distance in tracks.jsonl;
overall, per --bins as eval bins distances, and per ground-truth class), the
range-rate error where the ground truth has one, and for objects that pass
the camera their range-rate error and the error of the predicted time to
closest approach (docs/tracking.md).
)";
}  // namespace

OD_COMMAND_NAMED(eval_track, "eval-track", "score tracks against MOTChallenge ground truth: MOTA, IDF1, HOTA and distance errors", kMore, run_eval_track);
