#pragma once
// Where the calibration reaches the geometric-prior distance head: the
// geometry layer's lens, principal point and nominal pose, sampled into the
// model layer's torch-free GeoPriorTable (model/geo_prior.hpp).
#include "omnidist/geometry/calibration.hpp"
#include "omnidist/model/geo_prior.hpp"

namespace omnidist::data {
class Dataset;
}
namespace omnidist::model {
class YoloImpl;
}

namespace omnidist::engine {

/// θ(r) on a uniform grid from the principal point out to the farthest image
/// corner (or the lens' image circle, whichever is nearer), by Lens::theta.
model::GeoPriorTable geo_prior_table(const geometry::Calibration& c);

/// For a model with distance_head 'geometric_prior': set the prior from the
/// dataset's calibration.yaml. Without one, a model that already carries a
/// calibration (from its checkpoint) keeps it; otherwise ConfigError naming
/// model.distance_head. No-op for other models.
void set_geo_prior_from_dataset(model::YoloImpl& m, const data::Dataset& ds);

}  // namespace omnidist::engine
