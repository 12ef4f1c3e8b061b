#pragma once
// Synthetic fisheye video sequences for tracking, with exact ground truth
// (docs/datasets.md "Synthetic sequences").
//
// The still generator's scenes (data/synth.hpp: presets, lens, objects, the
// ray-cast renderer) set in motion: every object follows a path on the ground
// plane, a function of continuous time, so its distance and range rate are
// known exactly at any instant.
//   people   0.8–1.8 m/s; the heading wanders (loaf) or keeps to a sidewalk (ulm),
//            turning at most 1 rad/s
//   cars     3–12 m/s, straight along their lane (ulm; the ego car stands still)
//   boats    1–8 m/s, straight; some lie at anchor, buoys stay put (boat)
// The view is the disc of radius d_max around the nadir: an object is in the
// scene (rendered and labelled) while its contact distance is at most d_max, so
// tracks are born and die at that circle. Each sequence also stages encounters
// at about mid-time: two objects whose paths cross, and one passing behind a
// nearer one (partial occlusion). The boat camera rolls, pitches and heaves
// (sinusoids of a few degrees, periods of a few seconds); the other rigs stay at
// the preset's nominal pose. Everything is a function of (preset, seed,
// duration = frames / fps) and the image options.
//
//   SynthSequenceOptions o; o.preset = "ulm"; o.frames = 100; o.fps = 10;
//   SynthSequenceSummary s = write_synth_sequence(o, "datasets/seq-ulm");
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "omnidist/data/synth.hpp"
#include "omnidist/geometry/camera.hpp"

namespace omnidist::data {

struct SynthSequenceOptions {
  std::string preset = "ulm";  ///< loaf | ulm | boat
  int frames = 100;            ///< frames to render (--frames)
  double fps = 10;             ///< frames per second; time step 1/fps (--fps)
  int imgsz = 512;             ///< square image side (px)
  uint64_t seed = 0;
  int supersample = 2;         ///< rays per pixel side (2 = 2x2)
  int workers = 0;             ///< render threads, <= 0 = cores + 1
  std::string ext = "jpg";     ///< jpg | png (--format)
  /// Boat preset: scale of the camera's roll, pitch and heave (0: steady
  /// water, the sequence's condition "steady"; > 0: "dynamic"). --camera-motion
  double camera_motion = 1;
  bool progress = true;        ///< draw a progress bar
  /// A non-empty output folder is refused unless set; then what a sequence holds
  /// (seqinfo.ini, img1/, gt/, calibration.yaml) is removed first.
  bool overwrite = false;
};

/// Throws omnidist::Error naming the flag of the first bad option.
void check_synth_sequence_options(const SynthSequenceOptions& o);

/// The true state of one object of a sequence at one instant.
struct SynthObjectState {
  int object = 0;                    ///< index in the sequence (not the track id)
  int cls = 0;                       ///< class index into the preset's names
  Eigen::Vector2d position{0, 0};    ///< reference point on the ground (m, world axes)
  Eigen::Vector2d velocity{0, 0};    ///< m/s
  double heading = 0;                ///< direction of travel (rad)
  double speed = 0;                  ///< |velocity|, constant along the path
  Eigen::Vector2d contact{0, 0};     ///< nearest footprint point to the nadir (ground x, y)
  double distance = 0;               ///< |contact|: ground distance from the nadir (m)
  double range_rate = 0;             ///< d distance / dt (m/s)
  bool in_view = false;              ///< distance <= d_max: in the scene and labelled
};

/// The moving world of one sequence; const and thread-safe once built.
class SynthSequence {
 public:
  /// Checks the options (check_synth_sequence_options) and samples the paths.
  explicit SynthSequence(const SynthSequenceOptions& o);

  const SynthPreset& preset() const;
  /// The motion condition (boat: "dynamic", or "steady" with camera_motion 0; else ""),
  /// written to seqinfo.ini as `condition=`.
  const std::string& condition() const;
  int frames() const;
  double fps() const;
  /// Time of frame `f` (0-based): f / fps seconds.
  double frame_time(int f) const;
  int object_count() const;
  /// Every object's state at time t (seconds), in object order.
  std::vector<SynthObjectState> states(double t) const;
  /// The camera pose at time t (the boat's roll, pitch and heave; else nominal).
  geometry::Pose camera_pose(double t) const;
  /// The scene at time t: the objects in view, in object order; `objects`
  /// (when given) receives their object indices.
  SynthScene scene(double t, std::vector<int>* objects = nullptr) const;

 private:
  struct World;
  std::shared_ptr<const World> world_;
};

struct SynthSequenceSummary {
  int frames = 0;
  int rows = 0;                     ///< boxes in gt/gt.txt
  std::vector<int> track_objects;   ///< object index of track id k + 1
  double seconds = 0;
  double frames_per_s = 0;
};

/// Renders the sequence into `out_dir` in MOTChallenge layout: seqinfo.ini,
/// img1/000001.jpg …, gt/gt.txt (frame,id,x,y,w,h,1,class,visibility,distance,range_rate;
/// 1-based frames, ids and classes; the box of the unoccluded silhouette in
/// pixels; visibility = visible / unoccluded supersamples), gt/camera.txt
/// (frame,height,pitch_deg,roll_deg) and the nominal calibration.yaml. Files
/// depend only on the options (not on the thread count).
SynthSequenceSummary write_synth_sequence(const SynthSequenceOptions& o, const std::string& out_dir);

}  // namespace omnidist::data
