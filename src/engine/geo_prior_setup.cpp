#include "omnidist/engine/geo_prior_setup.hpp"

#include <algorithm>
#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::engine {

model::GeoPriorTable geo_prior_table(const geometry::Calibration& c) {
  model::GeoPriorTable t;
  t.cx = c.cx;
  t.cy = c.cy;
  t.width = c.width;
  t.height = c.height;
  t.camera_height = c.camera_height;
  const geometry::Camera cam = c.camera();
  const auto& R = cam.rotation();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t.rotation[3 * i + j] = R(i, j);
  double corner = 0;
  for (double x : {0.0, double(c.width)})
    for (double y : {0.0, double(c.height)}) corner = std::max(corner, std::hypot(x - c.cx, y - c.cy));
  // A hair past the corner so that every in-image foot point is inside the table.
  const double r_end = std::min(c.lens.max_radius(), corner * 1.001);
  const int64_t n = model::kGeoPriorLutSize;
  t.r_step = r_end / double(n - 1);
  t.theta.resize(size_t(n));
  // Nodes r_k = r_end·u(2 − u), u = k/(n − 1): denser towards the rim, where
  // θ(r) of a lens whose image circle ends inside the table (orthographic:
  // θ ≈ π/2 − √(2(f − r)/f)) is linear in u rather than in r.
  for (int64_t k = 0; k < n; ++k) {
    const double u = double(k) / double(n - 1);
    t.theta[size_t(k)] = c.lens.theta(std::min(r_end * u * (2 - u), r_end));
  }
  return t;
}

void set_geo_prior_from_dataset(model::YoloImpl& m, const data::Dataset& ds) {
  if (m.geo_prior.is_empty()) return;
  if (ds.config().calibration.empty()) {
    if (m.geo_prior->ready()) return;
    throw ConfigError("model.distance_head", "geometric_prior needs a calibration; dataset " + ds.config().root +
                                                 " has no `calibration:`");
  }
  m.set_geo_prior(geo_prior_table(geometry::read_calibration(ds.config().calibration_path())));
}

}  // namespace omnidist::engine
