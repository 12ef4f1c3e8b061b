#pragma once
// Fisheye <-> equirectangular projection of a level camera's image.
//
// Equirect pixel (u, v) (continuous, image spans [0, W] x [0, H]):
//   φ = 2π·u / W                     azimuth, φ = atan2(y - cy, x - cx) in the
//                                    fisheye (0 = towards +x, growing towards +y)
//   θ = θmin + (θmax - θmin)·v / H   polar angle from the optical axis
// and the fisheye point is (cx, cy) + r(θ)·(cos φ, sin φ).
//
// Boxes. A fisheye box maps to the (u, v) range of its region. Its rows come
// from the nearest point to the principal point and the farthest corner; its
// columns are the minimal arc of azimuths covering the box (boundary sampled,
// corners included). Seam representation: an EquirectBox has 0 <= x1 < W and
// x1 < x2 <= x1 + W; x2 > W means the box wraps past the right edge onto the
// left one (use split_at_seam() for up to two plain boxes). A box that
// contains the principal point covers every azimuth: x1 = 0, x2 = W.
//
//   EquirectMapper m(cam, {1024, 512});
//   cv::Mat eq = m.to_equirect(fisheye_bgr);
//   EquirectBox b = m.box_to_equirect({x1, y1, x2, y2});
#include <opencv2/core.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "omnidist/geometry/box.hpp"
#include "omnidist/geometry/camera.hpp"

namespace omnidist::geometry {

struct EquirectOptions {
  int width = 1024;
  int height = 512;
  double theta_min = 0.0;  ///< radians, row 0
  double theta_max = 0.0;  ///< radians, row H; <= 0 means the lens' max_theta()
};

/// Wrapped box: 0 <= x1 < W, x1 < x2 <= x1 + W (x2 > W wraps across the seam).
struct EquirectBox {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  bool wraps(int width) const { return x2 > width; }
  double width() const { return x2 - x1; }
  double height() const { return y2 - y1; }
};

/// One box when it does not wrap, else the part [x1, W] and the part [0, x2 - W].
std::vector<PixelBox> split_at_seam(const EquirectBox& b, int width);

class EquirectMapper {
 public:
  /// Uses the camera's intrinsics (lens, principal point, size); the pose is
  /// ignored (the projection is of the camera frame).
  EquirectMapper(const Camera& cam, EquirectOptions opt);

  const EquirectOptions& options() const { return opt_; }
  int width() const { return opt_.width; }
  int height() const { return opt_.height; }

  /// Equirect point of a fisheye point (u in [0, W)); nullopt beyond the lens.
  /// v may fall outside [0, H] when θ is outside [θmin, θmax].
  std::optional<cv::Point2d> fisheye_to_equirect(const cv::Point2d& p) const;
  /// Fisheye point of an equirect point (u taken modulo W); nullopt when θ is
  /// outside the lens' range.
  std::optional<cv::Point2d> equirect_to_fisheye(const cv::Point2d& q) const;

  /// Maps for cv::remap(fisheye, equirect, mx, my, ...): CV_32FC1, size W x H,
  /// fisheye pixel-centre coordinates; -1 where θ is outside the lens' range.
  std::pair<cv::Mat, cv::Mat> equirect_maps() const;
  /// Maps for cv::remap(pad_seam(equirect), fisheye, mx, my, ...): size of the
  /// fisheye image, coordinates into the seam-padded equirect image; -1 where
  /// the pixel's θ is outside [θmin, θmax] or beyond the lens.
  std::pair<cv::Mat, cv::Mat> fisheye_maps() const;
  /// The equirect image with one wrapped column added on each side, so that
  /// interpolation across the seam is continuous.
  static cv::Mat pad_seam(const cv::Mat& equirect);

  cv::Mat to_equirect(const cv::Mat& fisheye, int interpolation = 1 /*cv::INTER_LINEAR*/) const;
  cv::Mat to_fisheye(const cv::Mat& equirect, int interpolation = 1) const;

  /// Fisheye box -> wrapped equirect box (rows clipped to [0, H]).
  EquirectBox box_to_equirect(const PixelBox& b, int samples_per_side = 64) const;
  /// Wrapped equirect box -> tight fisheye box of its region (not clipped).
  PixelBox box_to_fisheye(const EquirectBox& b, int samples_per_side = 64) const;

 private:
  double theta_of_row(double v) const;
  double row_of_theta(double t) const;
  Camera cam_;
  EquirectOptions opt_;
};

}  // namespace omnidist::geometry
