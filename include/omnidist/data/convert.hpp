#pragma once
// `omnidist convert --to equirect`: the equirectangular twin of a fisheye
// dataset. Images are remapped with the geometry layer's maps (azimuth
// across, polar angle down; geometry/equirect.hpp), boxes mapped by sampling
// their boundary; a box across the 0/2π seam becomes two boxes (same class
// and distance), which the loader's azimuth roll joins again. Distances,
// classes, camera heights and conditions are unchanged; polygons are dropped
// (equirect training uses no rotation). The fisheye calibration is copied as
// calibration_fisheye.yaml and named in `info`, with the equirect parameters.
#include <string>

#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/diagnostics.hpp"

namespace omnidist::data {

struct EquirectConvertOptions {
  int width = 0;   ///< 0: twice the fisheye width
  int height = 0;  ///< 0: half the fisheye height
  double theta_min_deg = 0;
  double theta_max_deg = 0;  ///< 0: the lens' maximum angle
  int threads = 1;
  int jpeg_quality = 95;
  bool progress = false;
};

/// Convert `src` (dataset.yaml or folder, projection fisheye, with a
/// calibration) into `dst`. Bad samples are recorded in `diag` and skipped
/// (thrown without diag). Returns the written config.
DatasetConfig convert_to_equirect(const std::string& src, const std::string& dst,
                                  const EquirectConvertOptions& opt, Diagnostics* diag = nullptr);

}  // namespace omnidist::data
