#pragma once
// What each anchor of the detect head outputs, in order, and how the extra
// outputs after the class scores decode. Every reader of a head row (model,
// loss, NMS, evaluator, predictor, export, weight import) asks this struct for
// an offset instead of counting channels itself.
//
//   per anchor: cx cy w h | obj | cls_0 .. cls_{nc-1} | extras (distance, distance scale)
//   after NMS:  x1 y1 x2 y2 | score | class | extras (same order)
//
//   AnchorLayout l(1, {Extra::kDistance, Extra::kDistanceScale});
//   l.no();                        // 8
//   l.channel(Extra::kDistance);   // 6: decoded metres (raw: the normalised logit)
//   l.det_column(Extra::kDistanceScale);  // 7 in a [n, 6 + E] detection row
//
// Torch-free: the tensor decode lives with the model (YoloImpl::forward).
#include <cstdint>
#include <string>
#include <vector>

namespace omnidist::model {

/// An extra output per anchor after the class scores.
enum class Extra {
  kDistance,       ///< raw: logit of the normalised distance y; decoded: metres
  kDistanceScale,  ///< raw: logit of the bounded log-scale s; decoded: b = exp(s), in normalised units
};

/// The distance's likelihood family when the head predicts its scale.
enum class DistanceUncertainty { kNone, kLaplace, kGaussian };

/// "none" | "laplace" | "gaussian" (omnidist::Error naming the value otherwise).
DistanceUncertainty parse_distance_uncertainty(const std::string& s);
std::string to_string(DistanceUncertainty u);

/// The scale head's bounds: s = log b ∈ [kLogScaleMin, kLogScaleMax], b in
/// units of the normalised distance y ∈ [0, 1]: from 1e-4 (0.01 m at d_max
/// 100, linear) to the whole range. A bounded s keeps exp(s) finite and the
/// NLL's 1/b from exploding early in training.
inline constexpr double kLogScaleMin = -9.210340371976184;  // log(1e-4)
inline constexpr double kLogScaleMax = 0.0;
/// b of a fresh model's scale channel (normalised units; 1.2 m at d_max 12).
inline constexpr double kDistanceScaleInit = 0.1;
/// b from the scale channel's sigmoid output p: exp(min + (max − min)·p).
double distance_scale_from_sigmoid(double p);

class AnchorLayout {
 public:
  static constexpr int64_t kBox = 0, kObj = 4, kCls = 5;            ///< head row
  static constexpr int64_t kDetScore = 4, kDetClass = 5, kDetExtras = 6;  ///< detection row after NMS

  AnchorLayout() = default;
  /// Extras in head order; distance scale needs the distance before it.
  AnchorLayout(int64_t nc, std::vector<Extra> extras);
  /// The model's layout: a distance when `distance`, its scale when `u` is not kNone.
  static AnchorLayout of(int64_t nc, bool distance, DistanceUncertainty u = DistanceUncertainty::kNone);
  /// A producer that tells only nc and its row width `no`: 0 extras, the
  /// distance, or the distance and its scale (omnidist::Error for more).
  static AnchorLayout from_columns(int64_t no, int64_t nc);

  int64_t nc() const { return nc_; }
  int64_t num_extras() const { return int64_t(extras_.size()); }
  int64_t no() const { return kCls + nc_ + num_extras(); }  ///< head row width
  int64_t cls_end() const { return kCls + nc_; }            ///< one past the last class score
  int64_t extras_begin() const { return kCls + nc_; }
  const std::vector<Extra>& extras() const { return extras_; }

  bool has(Extra e) const { return index_of(e) >= 0; }
  /// Head-row channel of `e` (omnidist::Error when the layout has none).
  int64_t channel(Extra e) const;
  int64_t det_columns() const { return kDetExtras + num_extras(); }  ///< detection row width
  /// Detection-row column of `e`, or −1 when absent.
  int64_t det_column(Extra e) const;

  /// "cx,cy,w,h (px), obj, cls_0..cls_{nc-1}, distance (m), distance_scale (b, normalised)".
  std::string describe() const;
  /// Names of the extras in order ("distance", "distance_scale").
  std::vector<std::string> extra_names() const;

  bool operator==(const AnchorLayout& o) const { return nc_ == o.nc_ && extras_ == o.extras_; }

 private:
  int64_t index_of(Extra e) const;
  int64_t nc_ = 1;
  std::vector<Extra> extras_;
};

}  // namespace omnidist::model
