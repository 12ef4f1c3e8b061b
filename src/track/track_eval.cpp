#include "omnidist/track/track_eval.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "omnidist/core/error.hpp"
#include "omnidist/eval/distance_errors.hpp"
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

void MeanError::add(double estimate, double truth) {
  ++n;
  abs_sum += std::abs(estimate - truth);
}
double MeanError::abs_err() const { return n ? abs_sum / double(n) : NAN; }

namespace {

double iou(const MotBox& a, const MotBox& b) {
  return eval::box_iou(a.x, a.y, a.x + a.w, a.y + a.h, b.x, b.y, b.x + b.w, b.y + b.h);
}

std::map<int, std::vector<const MotBox*>> by_frame(const std::vector<MotBox>& v) {
  std::map<int, std::vector<const MotBox*>> m;
  for (const auto& b : v) m[b.frame].push_back(&b);
  return m;
}

// The frame of each passing ground-truth object's closest approach: its true
// range has its minimum inside its track and is at least 1 m higher at both ends.
std::map<int, int> passing_objects(const std::vector<MotBox>& gt) {
  std::map<int, std::vector<const MotBox*>> by_id;
  for (const auto& b : gt)
    if (b.distance >= 0) by_id[b.id].push_back(&b);
  std::map<int, int> out;
  for (auto& [id, v] : by_id) {
    std::sort(v.begin(), v.end(), [](const MotBox* a, const MotBox* b) { return a->frame < b->frame; });
    const auto lowest = std::min_element(v.begin(), v.end(), [](auto* a, auto* b) { return a->distance < b->distance; });
    const double d = (*lowest)->distance;
    if (!(v.front()->distance >= d + 1 && v.back()->distance >= d + 1)) continue;
    // An extended object (a car alongside) stays at its least range for a
    // while: the closest approach is the middle of those frames.
    int first = -1, last = -1;
    for (const MotBox* b : v)
      if (b->distance <= d + 0.01) {
        if (first < 0) first = b->frame;
        last = b->frame;
      }
    out[id] = (first + last) / 2;
  }
  return out;
}

struct PairContext {
  const std::map<int, int>* passing;
  const std::map<std::pair<int, int>, float>* cpa_time;
  double fps;
  bool need_measured;
  std::vector<double> edges;
};

TrackClassResult& class_of(TrackEvalResult& r, int cls, const std::vector<double>& edges) {
  for (auto& c : r.classes)
    if (c.cls == cls) return c;
  TrackClassResult c;
  c.cls = cls;
  for (size_t i = 0; i + 1 < edges.size(); ++i) c.bins.push_back({edges[i], edges[i + 1], {}, {}, {}});
  r.classes.push_back(c);
  std::sort(r.classes.begin(), r.classes.end(), [](const auto& a, const auto& b) { return a.cls < b.cls; });
  for (auto& k : r.classes)
    if (k.cls == cls) return k;
  return r.classes.back();
}

// One matched pair's errors: overall, in its class, in its bin (eval's rule), and for a passing object.
void add_pair(TrackEvalResult& r, const MotBox& g, const MotBox& t, float measured, const PairContext& ctx) {
  ++r.matched;
  if (!(g.distance >= 0) || !(t.distance >= 0)) return;
  if (ctx.need_measured && !(measured >= 0)) {
    ++r.unmeasured;
    return;
  }
  const int b = eval::distance_bin(g.distance, ctx.edges);
  TrackClassResult& c = class_of(r, g.cls, ctx.edges);
  const bool rate = std::isfinite(g.range_rate) && std::isfinite(t.range_rate);
  for (DistanceError* e : {&r.tracked, &c.tracked}) e->add(t.distance, g.distance, t.score);
  if (b >= 0)
    for (TrackDistanceBin* bin : {&r.bins[size_t(b)], &c.bins[size_t(b)]}) {
      bin->tracked.add(t.distance, g.distance, t.score);
      if (measured >= 0) bin->per_frame.add(measured, g.distance, t.score);
      if (rate) bin->rate.add(t.range_rate, g.range_rate);
    }
  if (measured >= 0)
    for (DistanceError* e : {&r.per_frame, &c.per_frame}) e->add(measured, g.distance, t.score);
  if (rate) {
    ++r.rate_n;
    r.rate_abs_sum += std::abs(t.range_rate - g.range_rate);
    c.rate.add(t.range_rate, g.range_rate);
  }
  const auto p = ctx.passing->find(g.id);
  if (p == ctx.passing->end()) return;
  if (rate) r.passing_rate.add(t.range_rate, g.range_rate);
  const auto ct = ctx.cpa_time->find({t.frame, t.id});
  if (ctx.fps > 0 && g.frame < p->second && ct != ctx.cpa_time->end() && std::isfinite(ct->second))
    r.tcpa.add(ct->second, (p->second - g.frame) / ctx.fps);
}

Json error_json(const DistanceError& e) {
  Json j = Json::object();
  j["n"] = Json(e.n);
  j["abs_err"] = Json(e.abs_err());
  j["w_err"] = Json(e.w_err());
  return j;
}

Json mean_json(const MeanError& e) {
  Json j = Json::object();
  j["n"] = Json(e.n);
  j["abs_err"] = Json(e.abs_err());
  return j;
}

Json bins_json(const std::vector<TrackDistanceBin>& bins) {
  Json list = Json::array();
  for (const auto& b : bins) {
    Json e = Json::object();
    e["lo"] = Json(b.lo), e["hi"] = Json(b.hi);
    e["tracked"] = error_json(b.tracked);
    e["per_frame"] = error_json(b.per_frame);
    e["range_rate"] = mean_json(b.rate);
    list.push_back(e);
  }
  return list;
}

}  // namespace

TrackEvalResult evaluate_tracks(const std::vector<MotBox>& gt, const std::vector<MotBox>& tracks,
                                const std::map<std::pair<int, int>, float>& measured,
                                const std::vector<double>& edges, double iou_thres,
                                const std::map<std::pair<int, int>, float>& cpa_time, double fps) {
  TrackEvalResult r;
  MotSequence seq;
  seq.gt = gt;
  seq.tracks = tracks;
  for (const auto& b : gt) seq.frames = std::max(seq.frames, b.frame);
  for (const auto& b : tracks) seq.frames = std::max(seq.frames, b.frame);
  r.mot = evaluate_mot(seq, iou_thres);
  for (size_t i = 0; i + 1 < edges.size(); ++i) r.bins.push_back({edges[i], edges[i + 1], {}, {}, {}});
  const auto passing = passing_objects(gt);
  r.passing_objects = static_cast<long>(passing.size());
  const PairContext ctx{&passing, &cpa_time, fps, !measured.empty(), edges};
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
      add_pair(r, *gs[size_t(i)], t, m == measured.end() ? -1.0f : m->second, ctx);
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
  Json d = Json::object();
  d["matched"] = Json(matched);
  d["unmeasured"] = Json(unmeasured);
  d["tracked"] = error_json(tracked);
  d["per_frame"] = error_json(per_frame);
  d["bins"] = bins_json(bins);
  Json cl = Json::array();
  for (const auto& c : classes) {
    Json e = Json::object();
    e["class"] = Json(c.cls);
    e["tracked"] = error_json(c.tracked);
    e["per_frame"] = error_json(c.per_frame);
    e["range_rate"] = mean_json(c.rate);
    e["bins"] = bins_json(c.bins);
    cl.push_back(e);
  }
  d["classes"] = cl;
  j["distance"] = d;
  Json rr = Json::object();
  rr["n"] = Json(rate_n);
  rr["abs_err"] = Json(rate_abs_err());
  j["range_rate"] = rr;
  Json pass = Json::object();
  pass["objects"] = Json(passing_objects);
  pass["range_rate"] = mean_json(passing_rate);
  pass["tcpa"] = mean_json(tcpa);
  j["passing"] = pass;
  return j;
}

TrackFrameValues read_track_frame_values(const std::string& jsonl) {
  TrackFrameValues out;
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
      for (const auto& t : j.at("tracks")) {
        const int id = t.at("id").get<int>();
        if (t.contains("measured_distance")) out.measured[{frame, id}] = t.at("measured_distance").get<float>();
        if (t.contains("cpa_time") && t.at("cpa_time").is_number()) out.cpa_time[{frame, id}] = t.at("cpa_time").get<float>();
      }
    } catch (const std::exception& e) {
      throw InputError(jsonl, no, std::string("not a tracks.jsonl line: ") + e.what());
    }
  }
  return out;
}

std::map<std::pair<int, int>, float> read_measured_distances(const std::string& jsonl) {
  return read_track_frame_values(jsonl).measured;
}

TrackEvalResult evaluate_track_files(const std::string& gt, const std::string& tracks,
                                     const std::vector<double>& edges, double iou_thres) {
  namespace fs = std::filesystem;
  const std::string gt_file = fs::is_directory(gt) ? (fs::path(gt) / "gt" / "gt.txt").string() : gt;
  const std::string trk_file = fs::is_directory(tracks) ? (fs::path(tracks) / "tracks.txt").string() : tracks;
  if (!fs::exists(gt_file)) throw InputError(gt_file, 0, "no ground truth (a MOTChallenge sequence has gt/gt.txt)");
  if (!fs::exists(trk_file)) throw InputError(trk_file, 0, "no tracks (a track run writes tracks.txt)");
  if (!(iou_thres > 0 && iou_thres <= 1))
    throw Error(fmt::format("--iou must be in (0, 1] (the IoU a track needs with a ground-truth box), got {}", iou_thres));
  // seqinfo.ini of the sequence (SEQ/seqinfo.ini beside gt/): its frame rate and length.
  const fs::path ini = fs::path(gt_file).parent_path().parent_path() / "seqinfo.ini";
  const double fps = seqinfo_frame_rate(ini.string());
  const long length = seqinfo_length(ini.string());
  const auto g = read_mot_file(gt_file, true), t = read_mot_file(trk_file, false);
  for (const auto* set : {&g, &t})
    for (const MotBox& b : *set)
      if (length > 0 && b.frame > length)
        throw InputError(set == &g ? gt_file : trk_file, b.line,
                         fmt::format("frame {} is past the sequence's {} frames (seqLength in {})", b.frame, length,
                                     ini.string()));
  const std::string jsonl = (fs::path(trk_file).parent_path() / "tracks.jsonl").string();
  const TrackFrameValues v = read_track_frame_values(jsonl);
  return evaluate_tracks(g, t, v.measured, edges, iou_thres, v.cpa_time, fps);
}

}  // namespace omnidist::track
