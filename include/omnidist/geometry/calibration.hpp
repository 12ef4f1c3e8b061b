#pragma once
// calibration.yaml: what a geometric method is allowed to know about a rig —
// lens model and parameters, principal point, image size, nominal camera
// height and optionally a nominal pose.
//
//   image_size: [512, 512]            # width, height (px)
//   principal_point: [256.0, 256.0]   # cx, cy (px; image spans [0,W]x[0,H])
//   camera_height: 5.0                # metres
//   lens:
//     model: equidistant              # equisolid|stereographic|orthographic|kannala_brandt|table
//     focal_px: 146.7                 # all models but table
//     k: [k1, k2, k3, k4]             # kannala_brandt only
//     theta_deg: [0, 10, ...]         # table only: angle from the optical axis
//     r_mm: [0, 0.31, ...]            # table only: radius on the chip
//     pixel_size_mm: 0.0055           # table only
//   pose: {pitch_deg: 0, roll_deg: 0, yaw_deg: 0}   # optional
//
// Unknown keys, keys the chosen model does not use, missing keys and bad
// values are InputError(file, line, "key '<key>': ...").
#include <optional>
#include <string>

#include "omnidist/geometry/camera.hpp"
#include "omnidist/geometry/lens.hpp"

namespace omnidist::geometry {

struct Calibration {
  Lens lens;
  double cx = 0, cy = 0;
  int width = 0, height = 0;
  double camera_height = 1.0;
  std::optional<Pose> pose;  ///< angles only (its height field is ignored)

  /// Camera at the nominal height with the nominal pose (level when absent).
  Camera camera() const;
  /// Same, at another height (e.g. a per-image height from meta/).
  Camera camera(double height) const;
  /// The calibration of the same rig imaged at width x height (isotropic
  /// scaling only: the scale factors of both axes must agree within 1e-6).
  Calibration scaled(int new_width, int new_height) const;
};

/// Parse YAML text; `source` names the file in error messages.
Calibration parse_calibration(const std::string& yaml_text, const std::string& source);
Calibration read_calibration(const std::string& path);
/// YAML text, numbers with 17 significant digits (a table's angles go
/// through degrees, so they read back to ~1e-16 relative).
std::string format_calibration(const Calibration& c);
/// Atomic write (omnidist::write_file_atomic).
void write_calibration(const std::string& path, const Calibration& c);

}  // namespace omnidist::geometry
