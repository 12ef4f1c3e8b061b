#include "omnidist/track/track_eval.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "omnidist/core/error.hpp"
#include "omnidist/eval/detection.hpp"
#include "omnidist/track/linear_assignment.hpp"
#include "omnidist/track/mot_io.hpp"

namespace omnidist::track {

void DistanceError::add(double estimate, double truth, double confidence) {
  const double e = std::abs(estimate - truth);
  ++n;
  abs_sum += e;
  if (truth > 0) {
    w_num += confidence * e / truth;
    w_den += confidence;
  }
}

double DistanceError::abs_err() const { return n ? abs_sum / double(n) : NAN; }
double DistanceError::w_err() const { return w_den > 0 ? w_num / w_den : NAN; }
double TrackEvalResult::rate_abs_err() const { return rate_n ? rate_abs_sum / double(rate_n) : NAN; }

namespace {

double iou(const MotBox& a, const MotBox& b) {
  return eval::box_iou(a.x, a.y, a.x + a.w, a.y + a.h, b.x, b.y, b.x + b.w, b.y + b.h);
}

std::map<int, std::vector<const MotBox*>> by_frame(const std::vector<MotBox>& v) {
  std::map<int, std::vector<const MotBox*>> m;
  for (const auto& b : v) m[b.frame].push_back(&b);
  return m;
}

// One matched pair's errors, overall and in its bin.
void add_pair(TrackEvalResult& r, const MotBox& g, const MotBox& t, float measured) {
  ++r.matched;
  if (!(g.distance >= 0) || !(t.distance >= 0)) return;
  TrackDistanceBin* bin = nullptr;
  for (auto& b : r.bins)
    if (g.distance >= b.lo && g.distance < b.hi) bin = &b;
  r.tracked.add(t.distance, g.distance, t.score);
  if (bin) bin->tracked.add(t.distance, g.distance, t.score);
  if (measured >= 0) {
    r.per_frame.add(measured, g.distance, t.score);
    if (bin) bin->per_frame.add(measured, g.distance, t.score);
  }
  if (std::isfinite(g.range_rate) && std::isfinite(t.range_rate)) {
    ++r.rate_n;
    r.rate_abs_sum += std::abs(t.range_rate - g.range_rate);
  }
}

Json error_json(const DistanceError& e) {
  Json j = Json::object();
  j["n"] = Json(e.n);
  j["abs_err"] = Json(e.abs_err());
  j["w_err"] = Json(e.w_err());
  return j;
}

}  // namespace

TrackEvalResult evaluate_tracks(const std::vector<MotBox>& gt, const std::vector<MotBox>& tracks,
                                const std::map<std::pair<int, int>, float>& measured,
                                const std::vector<double>& edges, double iou_thres) {
  TrackEvalResult r;
  MotSequence seq;
  seq.gt = gt;
  seq.tracks = tracks;
  for (const auto& b : gt) seq.frames = std::max(seq.frames, b.frame);
  for (const auto& b : tracks) seq.frames = std::max(seq.frames, b.frame);
  r.mot = evaluate_mot(seq, iou_thres);
  for (size_t i = 0; i + 1 < edges.size(); ++i) r.bins.push_back({edges[i], edges[i + 1], {}, {}});
  const auto g_frames = by_frame(gt), t_frames = by_frame(tracks);
  for (const auto& [frame, gs] : g_frames) {
    auto it = t_frames.find(frame);
    if (it == t_frames.end()) continue;
    const auto& ts = it->second;
    const int rows = int(gs.size()), cols = int(ts.size());
    std::vector<double> score(size_t(rows) * cols);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) {
        const double s = iou(*gs[size_t(i)], *ts[size_t(j)]);
        score[size_t(i) * cols + j] = s >= iou_thres - 1e-9 ? s : 0.0;
      }
    const auto col = max_score_assignment(score, rows, cols, 0.0);
    for (int i = 0; i < rows; ++i) {
      if (col[size_t(i)] < 0) continue;
      const MotBox& t = *ts[size_t(col[size_t(i)])];
      const auto m = measured.find({frame, t.id});
      add_pair(r, *gs[size_t(i)], t, m == measured.end() ? -1.0f : m->second);
    }
  }
  return r;
}

Json TrackEvalResult::to_json() const {
  Json j = Json::object(), m = Json::object();
  m["mota"] = Json(mot.clear.mota);
  m["motp"] = Json(mot.clear.motp);
  m["idf1"] = Json(mot.identity.idf1);
  m["idp"] = Json(mot.identity.idp);
  m["idr"] = Json(mot.identity.idr);
  m["hota"] = Json(mot.hota.hota);
  m["deta"] = Json(mot.hota.deta);
  m["assa"] = Json(mot.hota.assa);
  m["loca"] = Json(mot.hota.loca);
  m["id_switches"] = Json(mot.clear.idsw);
  m["tp"] = Json(mot.clear.tp), m["fp"] = Json(mot.clear.fp), m["fn"] = Json(mot.clear.fn);
  m["gt"] = Json(mot.clear.gt);
  m["mostly_tracked"] = Json(mot.clear.mt), m["mostly_lost"] = Json(mot.clear.ml), m["fragmentations"] = Json(mot.clear.frag);
  j["mot"] = m;
  Json d = Json::object(), bin_list = Json::array();
  d["matched"] = Json(matched);
  d["tracked"] = error_json(tracked);
  d["per_frame"] = error_json(per_frame);
  for (const auto& b : bins) {
    Json e = Json::object();
    e["lo"] = Json(b.lo), e["hi"] = Json(b.hi);
    e["tracked"] = error_json(b.tracked);
    e["per_frame"] = error_json(b.per_frame);
    bin_list.push_back(e);
  }
  d["bins"] = bin_list;
  j["distance"] = d;
  Json rr = Json::object();
  rr["n"] = Json(rate_n);
  rr["abs_err"] = Json(rate_abs_err());
  j["range_rate"] = rr;
  return j;
}

std::map<std::pair<int, int>, float> read_measured_distances(const std::string& jsonl) {
  std::map<std::pair<int, int>, float> out;
  std::ifstream in(jsonl);
  if (!in) return out;
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (line.empty()) continue;
    try {
      const Json j = Json::parse(line);
      const int frame = j.at("frame").get<int>();
      for (const auto& t : j.at("tracks"))
        if (t.contains("measured_distance")) out[{frame, t.at("id").get<int>()}] = t.at("measured_distance").get<float>();
    } catch (const std::exception& e) {
      throw InputError(jsonl, no, std::string("not a tracks.jsonl line: ") + e.what());
    }
  }
  return out;
}

TrackEvalResult evaluate_track_files(const std::string& gt, const std::string& tracks,
                                     const std::vector<double>& edges, double iou_thres) {
  namespace fs = std::filesystem;
  const std::string gt_file = fs::is_directory(gt) ? (fs::path(gt) / "gt" / "gt.txt").string() : gt;
  const std::string trk_file = fs::is_directory(tracks) ? (fs::path(tracks) / "tracks.txt").string() : tracks;
  if (!fs::exists(gt_file)) throw InputError(gt_file, 0, "no ground truth (a MOTChallenge sequence has gt/gt.txt)");
  if (!fs::exists(trk_file)) throw InputError(trk_file, 0, "no tracks (a track run writes tracks.txt)");
  const std::string jsonl = (fs::path(trk_file).parent_path() / "tracks.jsonl").string();
  return evaluate_tracks(read_mot_file(gt_file, true), read_mot_file(trk_file, false), read_measured_distances(jsonl),
                         edges, iou_thres);
}

}  // namespace omnidist::track
