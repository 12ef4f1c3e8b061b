#include "omnidist/model/anchor_layout.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::model {

DistanceUncertainty parse_distance_uncertainty(const std::string& s) {
  if (s == "none") return DistanceUncertainty::kNone;
  if (s == "laplace") return DistanceUncertainty::kLaplace;
  if (s == "gaussian") return DistanceUncertainty::kGaussian;
  throw Error("distance_uncertainty must be 'none', 'laplace' or 'gaussian', got '" + s + "'");
}

std::string to_string(DistanceUncertainty u) {
  switch (u) {
    case DistanceUncertainty::kLaplace: return "laplace";
    case DistanceUncertainty::kGaussian: return "gaussian";
    default: return "none";
  }
}

double distance_scale_from_sigmoid(double p) { return std::exp(kLogScaleMin + (kLogScaleMax - kLogScaleMin) * p); }

AnchorLayout::AnchorLayout(int64_t nc, std::vector<Extra> extras) : nc_(nc), extras_(std::move(extras)) {
  OD_CHECK(nc_ >= 1, "AnchorLayout: nc must be >= 1, got ", nc_);
  for (std::size_t i = 0; i < extras_.size(); ++i)
    for (std::size_t j = i + 1; j < extras_.size(); ++j)
      OD_CHECK(extras_[i] != extras_[j], "AnchorLayout: an extra output appears twice");
  if (has(Extra::kDistanceScale))
    OD_CHECK(has(Extra::kDistance) && index_of(Extra::kDistance) < index_of(Extra::kDistanceScale),
             "AnchorLayout: the distance scale needs the distance before it");
}

AnchorLayout AnchorLayout::of(int64_t nc, bool distance, DistanceUncertainty u) {
  std::vector<Extra> e;
  if (distance) e.push_back(Extra::kDistance);
  if (distance && u != DistanceUncertainty::kNone) e.push_back(Extra::kDistanceScale);
  return AnchorLayout(nc, std::move(e));
}

AnchorLayout AnchorLayout::from_columns(int64_t no, int64_t nc) {
  const int64_t e = no - kCls - nc;
  OD_CHECK(nc >= 1 && e >= 0, "a head row of ", no, " outputs cannot hold box 4 + obj 1 + ", nc, " classes");
  OD_CHECK(e <= 2, "a head row of ", no, " outputs with ", nc, " classes has ", e,
           " extra outputs; known are the distance and its scale");
  return of(nc, e >= 1, e == 2 ? DistanceUncertainty::kLaplace : DistanceUncertainty::kNone);
}

int64_t AnchorLayout::index_of(Extra e) const {
  for (std::size_t i = 0; i < extras_.size(); ++i)
    if (extras_[i] == e) return int64_t(i);
  return -1;
}

int64_t AnchorLayout::channel(Extra e) const {
  const int64_t i = index_of(e);
  OD_CHECK(i >= 0, "the head has no ", e == Extra::kDistance ? "distance" : "distance scale", " output");
  return extras_begin() + i;
}

int64_t AnchorLayout::det_column(Extra e) const {
  const int64_t i = index_of(e);
  return i < 0 ? -1 : kDetExtras + i;
}

std::vector<std::string> AnchorLayout::extra_names() const {
  std::vector<std::string> n;
  for (Extra e : extras_) n.push_back(e == Extra::kDistance ? "distance" : "distance_scale");
  return n;
}

std::string AnchorLayout::describe() const {
  std::string s = "cx,cy,w,h (px), obj, cls_0..cls_" + std::to_string(nc_ - 1);
  for (Extra e : extras_) s += e == Extra::kDistance ? ", distance (m)" : ", distance_scale (b, normalised units)";
  return s;
}

}  // namespace omnidist::model
