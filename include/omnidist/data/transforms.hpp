#pragma once
// Fisheye-safe augmentation (docs/datasets.md "Augmentation").
//
// Fisheye input: one warp composed of a rotation about the principal point
// (uniform in ±rotate degrees; 180 = any angle), flips about the principal
// point's vertical (fliplr) and horizontal (flipud) lines, and, off by default
// because they break the fisheye geometry, YOLOv7's random_perspective terms
// (degrees, translate, scale, shear, perspective) centred on the principal
// point; then HSV jitter. Boxes follow the warp: from the warped polygon when
// the object has one (a tight box of the warped silhouette), else from the
// four warped box corners (a box that contains the object but grows with the
// rotation: up to ×√2 per side at 45°).
// Equirectangular input: azimuth roll (a horizontal circular shift: uniform in
// ±rotate degrees always, plus a uniform full-circle roll with probability
// `roll`), a horizontal flip (fliplr), colour; boxes crossing the seam are
// split in two (and a pair split at the old seam is joined first).
// Distances, classes and angles pass unchanged through every transform.
//
// Pixel convention: continuous coordinates, the image spans [0, W] x [0, H].
#include <opencv2/core.hpp>

#include <array>
#include <string>

#include "omnidist/data/rng.hpp"
#include "omnidist/data/sample.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::data {

struct TransformOptions {
  float rotate = 0;    ///< ± degrees about the principal point (equirect: of azimuth roll)
  float fliplr = 0.5f;  ///< probability of a flip about the vertical line through the pp
  float flipud = 0;    ///< probability of a flip about the horizontal line (fisheye only)
  float hsv_h = 0.015f, hsv_s = 0.7f, hsv_v = 0.4f;  ///< YOLOv7 HSV gains
  // YOLOv7 random_perspective, about the principal point; off for fisheye.
  float degrees = 0, translate = 0, scale = 0, shear = 0, perspective = 0;
  float mosaic = 0;  ///< probability of a 4-image mosaic (loader)
  float roll = 0;    ///< equirect: probability of a uniform full-circle azimuth roll
  int fill = 0;      ///< value of pixels warped in from outside (fisheye border is black)
  // Box filter after a geometric transform (YOLOv7 box_candidates).
  float min_size = 2;          ///< px, both sides
  float min_area_ratio = 0.1f;  ///< kept area / area before clipping
  float max_aspect = 20;

  /// No augmentation at all (validation).
  static TransformOptions none();
  /// Read the `hyp` keys of a config (rotate, fliplr, flipud, hsv_*, degrees,
  /// translate, scale, shear, perspective, mosaic, roll); absent keys keep defaults.
  static TransformOptions from_config(const Config& cfg, const std::string& section = "hyp");
  bool any_geometric() const;
};

/// 3x3 transforms in continuous pixel coordinates.
cv::Matx33d rotation_about(cv::Point2f centre, double degrees);  ///< +: counter-clockwise on screen
cv::Matx33d flip_about(cv::Point2f centre, bool lr, bool ud);
/// YOLOv7's random_perspective matrix (T·S·R·P·C) about `centre`; draws 7 numbers.
cv::Matx33d random_perspective_matrix(cv::Point2f centre, cv::Size size,
                                      const TransformOptions& o, Rng& rng);

/// Warp image and objects by M (output of the same size). Objects whose box
/// fails the filter are dropped. Pure flips about the centre use cv::flip (exact).
void warp_sample(Sample& s, const cv::Matx33d& M, const TransformOptions& o);
/// Circular horizontal shift by `shift` px (equirect), splitting seam boxes.
void roll_sample(Sample& s, int shift, const TransformOptions& o);
/// YOLOv7 augment_hsv on a BGR uint8 image, in place. Draws 3 numbers.
void hsv_jitter(cv::Mat& bgr, float hgain, float sgain, float vgain, Rng& rng);

/// The whole pipeline for one sample (image already at model size).
/// `pp`: principal point in pixels of s.image. Draws a fixed count of numbers.
void augment(Sample& s, cv::Point2f pp, bool equirect, const TransformOptions& o, Rng& rng);

/// YOLOv7 4-image mosaic: the four images (each at most `size` on its long
/// side) are placed around a random centre on a 2·size canvas (grey 114),
/// the central size×size window is returned. Objects offset, clipped, filtered.
Sample mosaic4(const std::array<const Sample*, 4>& parts, int size, const TransformOptions& o,
               Rng& rng);

/// Clip a box to the image and apply the filter; false = drop the object.
bool clip_and_filter(cv::Rect2f& box, cv::Size size, const TransformOptions& o);

}  // namespace omnidist::data
