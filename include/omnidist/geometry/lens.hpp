#pragma once
// Radially symmetric fisheye lens models: image radius r (pixels) as a
// function of the angle θ (radians) between a ray and the optical axis, and the
// inverse. Every model is strictly increasing on [0, max_theta()], which may
// exceed π/2 (FOV > 180°). Formulas: docs/geometry.md.
//
//   auto lens = Lens::equidistant(160.0);        // r = 160·θ
//   double r = lens.radius(1.6);                 // θ > 90° is fine
//   double t = lens.theta(r);                    // == 1.6 up to 1e-12
#include <array>
#include <string>
#include <vector>

namespace omnidist::geometry {

enum class LensModel { Equidistant, Equisolid, Stereographic, Orthographic, KannalaBrandt, Table };

/// "equidistant", "equisolid", "stereographic", "orthographic", "kannala_brandt", "table".
std::string to_string(LensModel m);
/// Inverse of to_string; throws omnidist::Error listing the valid names.
LensModel lens_model_from_string(const std::string& name);

class Lens {
 public:
  Lens();  ///< equidistant, f = 1 px

  static Lens equidistant(double f_px);    ///< r = f·θ,            θ ≤ π
  static Lens equisolid(double f_px);      ///< r = 2f·sin(θ/2),    θ ≤ π
  static Lens stereographic(double f_px);  ///< r = 2f·tan(θ/2),    θ ≤ 0.999π
  static Lens orthographic(double f_px);   ///< r = f·sin θ,        θ ≤ π/2
  /// r = f·θ·(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸); valid up to the first θ ≤ π
  /// where dr/dθ stops being positive (so beyond 90° when the polynomial allows).
  static Lens kannala_brandt(double f_px, std::array<double, 4> k);
  /// Measured table: θ (radians, strictly increasing) ↔ r on chip (mm, strictly
  /// increasing), divided by the pixel size (mm/px). A missing (0, 0) first
  /// entry is added. Interpolated by monotone cubic Hermite (Fritsch–Carlson,
  /// PCHIP) in θ → r, inverted exactly on the same curve.
  static Lens table(std::vector<double> theta_rad, std::vector<double> r_mm, double pixel_size_mm);

  LensModel model() const { return model_; }
  /// Focal length in px (table: dr/dθ at θ = 0 of the interpolant).
  double focal() const { return f_; }
  const std::array<double, 4>& kb_coeffs() const { return k_; }
  const std::vector<double>& table_theta() const { return tab_theta_; }
  const std::vector<double>& table_r_mm() const { return tab_r_mm_; }
  double pixel_size_mm() const { return pixel_mm_; }

  double max_theta() const { return max_theta_; }  ///< validity limit (rad)
  double max_radius() const { return max_r_; }     ///< radius(max_theta()) in px

  /// Image radius in px for angle θ; NaN outside [0, max_theta()].
  double radius(double theta) const;
  /// dr/dθ in px/rad; NaN outside [0, max_theta()].
  double dradius(double theta) const;
  /// Angle for image radius r (px); NaN outside [0, max_radius()].
  double theta(double r_px) const;

  /// Same lens imaged at `s` times the resolution (r scales by s).
  Lens scaled(double s) const;

 private:
  double radius_unchecked(double theta) const;
  double dradius_unchecked(double theta) const;
  void build_table();

  LensModel model_;
  double f_ = 1.0;
  std::array<double, 4> k_{0, 0, 0, 0};
  std::vector<double> tab_theta_, tab_r_mm_;  // as given (plus the (0,0) entry)
  std::vector<double> tab_r_px_, tab_slope_;  // PCHIP nodes in px and dr/dθ
  double pixel_mm_ = 0.0;
  double max_theta_ = 0.0, max_r_ = 0.0;
};

}  // namespace omnidist::geometry
