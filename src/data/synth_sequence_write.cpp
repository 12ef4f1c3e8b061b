// Writing a synthetic sequence in MOTChallenge layout: worker threads render
// whole frames; track ids are given afterwards, by first appearance, so the
// files depend on the options only.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/synth_sequence.hpp"
#include "omnidist/geometry/calibration.hpp"
#include "synth_internal.hpp"

namespace omnidist::data {
namespace {
constexpr double kRadToDeg = 180 / 3.14159265358979323846;
// Supersamples an object's unoccluded silhouette needs to be labelled (the still generator's threshold).
constexpr int kMinSamples = 8;

struct Row {
  int object = 0, cls = 0;
  geometry::PixelBox box;
  double visibility = 1, distance = 0, range_rate = 0;
};

struct FrameResult {
  std::vector<Row> rows;  // by object index
  geometry::Pose pose;
};

std::string frame_name(int f, const std::string& ext) { return fmt::format("{:06d}.{}", f + 1, ext); }

// Renders frame f (0-based), writes its image and returns its labelled objects.
FrameResult render_frame(const SynthSequence& seq, const SynthSequenceOptions& o, const std::string& out, int f) {
  const double t = seq.frame_time(f);
  std::vector<int> objects;
  const SynthScene scene = seq.scene(t, &objects);
  const SynthRendered r = render_synth_scene(scene, o.supersample);
  synth_detail::write_image_file(out + "/img1/" + frame_name(f, o.ext), r.image);
  const std::vector<SynthObjectState> states = seq.states(t);
  FrameResult res;
  res.pose = scene.camera.pose();
  for (size_t k = 0; k < r.extents.size(); ++k) {
    const SynthObjectExtent& e = r.extents[k];
    if (e.full_samples < kMinSamples) continue;  // out of the image or too small to see
    const SynthObjectState& s = states[size_t(objects[k])];
    res.rows.push_back({s.object, s.cls, e.full_box, double(e.visible_samples) / e.full_samples, s.distance,
                        s.range_rate});
  }
  return res;
}

// Track id of each object (0: never labelled), by first appearance; `track_objects` lists them by id.
std::vector<int> assign_ids(const std::vector<FrameResult>& frames, int n_objects, std::vector<int>& track_objects) {
  std::vector<int> id(size_t(n_objects), 0);
  track_objects.clear();
  for (const FrameResult& fr : frames)
    for (const Row& r : fr.rows)
      if (id[size_t(r.object)] == 0) {
        track_objects.push_back(r.object);
        id[size_t(r.object)] = int(track_objects.size());
      }
  return id;
}

// No "-0.0000" for values that round to zero.
double tidy(double v) { return std::abs(v) < 5e-5 ? 0.0 : v; }

// gt.txt: frame,id,x,y,w,h,1,class,visibility,distance,range_rate, by frame then id.
std::string format_gt(const std::vector<FrameResult>& frames, const std::vector<int>& id) {
  std::string text;
  for (size_t f = 0; f < frames.size(); ++f) {
    std::vector<Row> rows = frames[f].rows;
    std::sort(rows.begin(), rows.end(),
              [&](const Row& a, const Row& b) { return id[size_t(a.object)] < id[size_t(b.object)]; });
    for (const Row& r : rows)
      text += fmt::format("{},{},{:.2f},{:.2f},{:.2f},{:.2f},1,{},{:.4f},{:.4f},{:.4f}\n", f + 1,
                          id[size_t(r.object)], r.box.x1, r.box.y1, r.box.width(), r.box.height(), r.cls + 1,
                          r.visibility, r.distance, tidy(r.range_rate));
  }
  return text;
}

// camera.txt: frame,height,pitch_deg,roll_deg.
std::string format_camera(const std::vector<FrameResult>& frames) {
  std::string text;
  for (size_t f = 0; f < frames.size(); ++f) {
    const geometry::Pose& p = frames[f].pose;
    text += fmt::format("{},{:.4f},{:.4f},{:.4f}\n", f + 1, p.height, tidy(p.pitch * kRadToDeg),
                        tidy(p.roll * kRadToDeg));
  }
  return text;
}

// MOTChallenge's keys; a boat sequence adds its motion condition (steady |
// dynamic), which the ablation's condition table reads.
std::string format_seqinfo(const SynthSequenceOptions& o, const SynthSequence& seq, const std::string& out) {
  std::filesystem::path dir = std::filesystem::absolute(out).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();
  std::string s =
      fmt::format("[Sequence]\nname={}\nimDir=img1\nframeRate={:g}\nseqLength={}\nimWidth={}\nimHeight={}\nimExt=.{}\n",
                  dir.filename().string(), o.fps, o.frames, o.imgsz, o.imgsz, o.ext);
  if (o.preset == "boat") s += "condition=" + seq.condition() + "\n";
  return s;
}

}  // namespace

SynthSequenceSummary write_synth_sequence(const SynthSequenceOptions& o, const std::string& out_dir) {
  OD_CHECK(!out_dir.empty(), "synth: missing output folder (--out)");
  const SynthSequence seq(o);
  synth_detail::clear_output_folder(out_dir, o.overwrite, "sequence", {"seqinfo.ini", "img1", "gt", "calibration.yaml"});
  make_dirs(out_dir + "/img1");
  make_dirs(out_dir + "/gt");
  geometry::write_calibration(out_dir + "/calibration.yaml", seq.preset().nominal);

  const int workers = synth_detail::default_workers(o.workers, o.frames);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<FrameResult> frames(size_t(o.frames));
  synth_detail::for_each_index(o.frames, workers, o.progress ? "synth " + o.preset + " sequence" : "", "frame",
                               [&](int f) { frames[size_t(f)] = render_frame(seq, o, out_dir, f); });

  SynthSequenceSummary sum;
  const std::vector<int> id = assign_ids(frames, seq.object_count(), sum.track_objects);
  write_file_atomic(out_dir + "/gt/gt.txt", format_gt(frames, id));
  write_file_atomic(out_dir + "/gt/camera.txt", format_camera(frames));
  write_file_atomic(out_dir + "/seqinfo.ini", format_seqinfo(o, seq, out_dir));
  sum.frames = o.frames;
  for (const FrameResult& fr : frames) sum.rows += int(fr.rows.size());
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.frames_per_s = sum.frames / std::max(sum.seconds, 1e-9);
  spdlog::info("synth {} sequence: {} frames at {:g} fps, {} tracks, {} boxes in {:.1f} s ({:.1f} frames/s, {} workers) -> {}",
               o.preset, sum.frames, o.fps, sum.track_objects.size(), sum.rows, sum.seconds, sum.frames_per_s,
               workers, out_dir);
  return sum;
}

}  // namespace omnidist::data
