#pragma once
// Synthetic 360° fisheye datasets with exact ground truth (docs/geometry.md,
// "Synthetic data").
//
// A scene is a ground plane (grass, asphalt or water), a sky, and objects built
// from vertical cylinders, spheres and yawed boxes standing on the ground. It is
// rendered by casting rays through the lens model (supersampled per pixel);
// each object's box is the tight box of its rendered (visible) silhouette, its
// distance the ground distance from the nadir point below the camera to the
// nearest point of its ground footprint (the parts that touch the ground).
//
// Presets (after the paper's datasets; docs/geometry.md "Synthetic data"):
//   loaf  static cameras 2–8 m high, people, d_max 36 m, measured θ↔r table lens
//   ulm   vehicle pole mount ~3 m with vibration, people + cars on a road, d_max 12 m,
//         Kannala–Brandt lens
//   boat  mast ~6 m on water, boats + buoys, d_max 300 m, equisolid lens; half the
//         images `steady`, half `dynamic` (larger pitch/roll and heave)
// calibration.yaml holds the NOMINAL rig; every image varies around it (height,
// principal point, tilt) scaled by `perturb` (0 = every image is the nominal rig).
//
//   SynthOptions o; o.preset = "loaf"; o.n = 100; o.out = "datasets/synth-loaf";
//   SynthSummary s = generate_synth_dataset(o);
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "omnidist/geometry/box.hpp"
#include "omnidist/geometry/calibration.hpp"
#include "omnidist/geometry/camera.hpp"

namespace omnidist::data {

struct SynthOptions {
  std::string preset = "loaf";  ///< loaf | ulm | boat
  int n = 100;                  ///< images in total
  uint64_t seed = 0;
  int imgsz = 512;              ///< square image side (px)
  double perturb = 1.0;         ///< scale of the per-image rig variation, 0 = none
  int supersample = 2;          ///< rays per pixel side (2 = 2x2)
  int workers = 0;              ///< threads, <= 0 = cores + 1 (hides fsync waits)
  std::string out;              ///< dataset folder
  std::string ext = "png";      ///< png | jpg
  bool progress = true;         ///< draw a progress bar
  /// A non-empty `out` is refused unless set; then what a dataset holds
  /// (images/, labels/, polygons/, meta/, dataset.yaml, calibration.yaml) is removed first.
  bool overwrite = false;
  // Rig range (the generalization study, docs/reproducing.md): each one set
  // replaces the preset's per-image draw (drawn from a separate stream, so the
  // rest of the scene is the same as without it); unset = the preset's.
  std::vector<double> height_range;  ///< {lo, hi} m, uniform; calibration.yaml's nominal = the midpoint
  double tilt_deg = -1;              ///< >= 0: pitch, roll ~ N(0, tilt_deg°), clamped to ±3σ
  double pp_shift_px = -1;           ///< >= 0: principal point offset uniform in ±this (px at 512, scaled)
  std::string lens;                  ///< "" = the preset's; equidistant | equisolid | stereographic,
                                     ///< same image circle and field of view (also in calibration.yaml)
};

/// What a preset is, at a given image size.
struct SynthPreset {
  std::string name;
  std::vector<std::string> names;   ///< class names (index = class id)
  double d_max = 0;                 ///< metres
  double fov_deg = 0;               ///< full field of view of the image circle
  geometry::Calibration nominal;    ///< the rig calibration.yaml describes
};
/// Throws omnidist::Error for an unknown name or imgsz < 32.
SynthPreset synth_preset(const std::string& name, int imgsz);
/// The preset with the rig-range options applied (lens, nominal height).
SynthPreset synth_preset(const SynthOptions& o);

enum class SynthShape { Cylinder, Sphere, Box };
enum class SynthGround { Grass, Asphalt, Water, Road };

/// One primitive, in ground coordinates: (x, y) on the ground plane relative to
/// the nadir point below the camera (metres, world axes), heights above ground.
struct SynthPart {
  SynthShape shape = SynthShape::Cylinder;
  Eigen::Vector2d centre{0, 0};
  double z0 = 0, z1 = 1;       ///< bottom and top height (cylinder, box)
  double radius = 0.25;        ///< cylinder, sphere (sphere centre height = z0)
  double half_length = 0.5, half_width = 0.5, yaw = 0;  ///< box (length along yaw)
  cv::Vec3f rgb{1, 1, 1};      ///< albedo in [0, 1]
  bool grounded = false;       ///< touches the ground: part of the footprint
};

struct SynthObject {
  int cls = 0;
  std::vector<SynthPart> parts;
  Eigen::Vector2d contact{0, 0};  ///< nearest footprint point to the nadir (ground x, y)
  double distance = 0;            ///< |contact|, metres
};

struct SynthScene {
  geometry::Camera camera;  ///< the image's own rig (pose.height = camera height)
  SynthGround ground = SynthGround::Grass;
  uint64_t texture_seed = 0;
  std::vector<SynthObject> objects;
  std::vector<SynthPart> props;  ///< rendered, never labelled (the ego vehicle or deck)
  std::string condition;  ///< "static", "moving", "steady" or "dynamic"
  Eigen::Vector3d sun{0.3, 0.2, -0.93};  ///< unit direction towards the sun (world, z down)
  double fov_deg = 200;
  double haze_m = 600;  ///< distance at which the ground fades 63% into the horizon colour
};

/// Nearest point of a footprint (grounded parts) to the nadir and its distance.
Eigen::Vector2d footprint_contact(const std::vector<SynthPart>& parts);

/// The scene of image `index`: a function of (seed, index, preset, perturb) only.
SynthScene sample_synth_scene(const SynthPreset& p, const SynthOptions& o, int index);

struct SynthRenderedObject {
  int scene_index = 0;  ///< index into SynthScene::objects
  int cls = 0;
  geometry::PixelBox box;  ///< tight box of the visible silhouette, subsample precision
  double distance = 0;
  std::vector<cv::Point2f> polygon;  ///< silhouette outline (pixels, edge coordinates)
  int visible_samples = 0;           ///< supersamples that see the object
  cv::Mat coverage;  ///< CV_8U, samples per pixel that see it (only with keep_masks)
};

/// What the rays saw of one scene object, occluded parts included.
struct SynthObjectExtent {
  geometry::PixelBox full_box;  ///< tight box of the unoccluded silhouette (supersample precision)
  int full_samples = 0;         ///< supersamples whose ray meets the object before the ground
  int visible_samples = 0;      ///< of those, the ones that see it first (not occluded)
};

struct SynthRendered {
  cv::Mat image;  ///< BGR uint8
  std::vector<SynthRenderedObject> objects;  ///< visible objects only
  std::vector<SynthObjectExtent> extents;    ///< one per scene object, in SynthScene::objects order
};

/// Ray-cast the scene. Objects seen by fewer than `min_samples` supersamples are dropped.
SynthRendered render_synth_scene(const SynthScene& s, int supersample = 2, bool keep_masks = false,
                                 int min_samples = 8);

struct SynthSummary {
  int images = 0;
  int objects = 0;
  double seconds = 0;
  double images_per_s = 0;
  std::vector<int> per_split;  ///< train, val, test image counts
};

/// Split of image `index`: 0 train, 1 val, 2 test (80/10/10 by index % 10).
int synth_split(int index);
/// File stem of image `index` ("000042").
std::string synth_stem(int index);

/// Render and write the dataset folder (docs/architecture.md "Contracts"): dataset.yaml,
/// calibration.yaml, images/, labels/, polygons/, meta/. Files depend only on
/// the options (not on the thread count).
SynthSummary generate_synth_dataset(const SynthOptions& o);

}  // namespace omnidist::data
