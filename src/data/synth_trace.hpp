#pragma once
// Ray-cast primitives of the synthetic renderer (src/data/synth_render.cpp):
// the scene's parts in camera-centred world coordinates, grouped into items
// (one per object or the props), and the ray tests against them.
#include <Eigen/Core>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "omnidist/data/synth.hpp"

namespace omnidist::data::synth_detail {

struct Hit {
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d n{0, 0, -1};
  int item = -1;  // traceable index
  int part = -1;
};

struct Part {
  SynthShape shape;
  Eigen::Vector3d c;  // world centre (cylinder/box: at mid height; sphere: centre)
  double r2 = 0, r = 0, zt = 0, zb = 0;  // world z of top / bottom (zt < zb)
  double cy = 1, sy = 0, hl = 0, hw = 0, hh = 0;
  cv::Vec3f rgb;
};

struct Item {
  int label = -1;  // scene object index, -1 for props
  Eigen::Vector3d bc;  // bounding sphere centre (world)
  double br2 = 0, bc2 = 0;
  std::vector<Part> parts;
  Eigen::Vector2d ground_c;  // ground centre, for the contact shadow
  double ground_r = 0, top = 0;
  int px0 = 0, py0 = 0, px1 = -1, py1 = -1;  // pixels its rays can come from
};

// A labelled item a ray meets, and where it enters it.
struct ItemHit {
  int label;
  double t;
};

/// The scene's objects (labelled by index) and props as ray-cast items, each with the pixel box
/// it can cover (the whole image when its bounding sphere holds the camera).
std::vector<Item> scene_items(const SynthScene& s, const geometry::Camera& cam, double h);

/// The nearest hit along the unit world direction `d` from the camera among the
/// items `active[0..n_active)`; `met` receives every labelled item the ray meets,
/// occluded or not, with its entry distance.
Hit trace(const std::vector<Item>& items, const int* active, int n_active, const Eigen::Vector3d& d,
          std::vector<ItemHit>& met);

}  // namespace omnidist::data::synth_detail
