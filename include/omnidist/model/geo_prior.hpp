#pragma once
// The geometric prior of the hybrid distance head (model.distance_head:
// geometric_prior, docs/model.md "Geometric-prior distance head"): the ground
// distance of each anchor's decoded box's foot point through the dataset's
// nominal calibration, computed in torch on the batch (the same geometry as
// Y7-Geo, geometry::foot_point_distance), and the correction that turns it
// into the head's distance:
//
//   d = min(d_prior, d_max) · exp(s · tanh(o))      o: the anchor's distance logit
//
// The model layer links only core, so the calibration arrives as plain numbers
// (GeoPriorTable: θ(r) sampled on a uniform radius grid, principal point,
// image size, rotation, nominal height) that the engine fills from the
// geometry layer (engine/geo_prior_setup.hpp). They live in fixed-shape
// buffers, so a checkpoint carries the calibration it was trained with.
#include <torch/torch.h>

#include <array>
#include <utility>
#include <vector>

namespace omnidist::model {

/// The calibration as the prior needs it; torch-free.
struct GeoPriorTable {
  /// θ (rad) at r_k = r_end·u(2 − u), u = k/(kGeoPriorLutSize − 1) (calibration px;
  /// denser towards the rim, engine::geo_prior_table), r_end = r_step·(kGeoPriorLutSize − 1)
  std::vector<double> theta;
  double r_step = 0;          ///< r_end / (kGeoPriorLutSize − 1), calibration px
  double cx = 0, cy = 0;      ///< principal point (calibration px)
  int width = 0, height = 0;  ///< calibration image size
  double camera_height = 1;   ///< nominal height (m)
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< world_from_camera, row-major
};

/// Entries of the θ(r) table (fixed, so buffers keep their shape across checkpoints).
constexpr int64_t kGeoPriorLutSize = 4096;
/// Polar features per box (GeoPriorImpl::polar_features): ρ, ρ², cos φ, sin φ.
constexpr int64_t kGeoPriorPolarFeatures = 4;

// Cloneable (not a plain Module): Module::clone_ of a plain child keeps the
// freshly built buffers, so a clone of the model (the bf16 training copy, a
// bf16 inference copy) would lose the calibration.
class GeoPriorImpl : public torch::nn::Cloneable<GeoPriorImpl> {
 public:
  GeoPriorImpl();
  /// (Re)registers the buffers, uncalibrated (Cloneable::clone copies them after).
  void reset() override;
  /// Fill the buffers (no gradient; keeps their device).
  void set(const GeoPriorTable& t);
  /// Whether set() was called (or a checkpoint restored a calibration).
  bool ready() const;

  /// Ground distance per metre of camera height of the foot point of each box
  /// (cx, cy, w, h in pixels of an in_h × in_w network input, shape [..., 4]),
  /// and whether it exists. The input is taken to be the calibration image
  /// letterboxed (isotropic scale, centred padding) to in_h × in_w. Invalid:
  /// the box holds the principal point, the foot point lies beyond the table
  /// (outside the image circle / image), or its ray misses the ground. Invalid
  /// entries hold 1 (finite, so no NaN reaches a gradient).
  std::pair<torch::Tensor, torch::Tensor> unit_distance(const torch::Tensor& boxes_xywh, int64_t in_h,
                                                        int64_t in_w) const;
  /// The foot point's polar position about the principal point, [..., 4]:
  /// ρ = r / r_end (the table's last radius: 1 at the far corner or the image
  /// circle), ρ², cos φ, sin φ (φ = atan2(dy, dx); 1, 0 at the principal point).
  torch::Tensor polar_features(const torch::Tensor& boxes_xywh, int64_t in_h, int64_t in_w) const;

  torch::Tensor lut;     ///< [kGeoPriorLutSize] θ in rad at the nodes of GeoPriorTable::theta
  torch::Tensor params;  ///< [8]: cx, cy, width, height, r_step, camera_height, ready, unused
  torch::Tensor rot;     ///< [3, 3]

 private:
  struct FootOffset {
    torch::Tensor dx, dy;  ///< foot point minus principal point, calibration px
    double r_end = 0;      ///< the table's last radius
  };
  FootOffset foot_offset(const torch::Tensor& boxes_xywh, int64_t in_h, int64_t in_w) const;
};
TORCH_MODULE(GeoPrior);

struct GeoPriorHeadOptions {
  int64_t channel = 5;        ///< index of the distance logit (AnchorLayout::channel(Extra::kDistance))
  double log_range = 1.0;     ///< s: the correction spans ×e^±s
  double d_max = 100;
  bool log_norm = false;      ///< distance normalisation: log(d+1)/log(d_max+1) instead of d/d_max
};

/// The hybrid head on raw Detect levels: where the prior exists, the distance
/// logit is replaced by logit(y(d)) with d as above, so that the loss's
/// sigmoid and the decoder see y(d) (same L1 on the normalised distance as
/// the learned head); elsewhere the learned logit stays. The boxes are
/// detached (the distance term does not move them). `decoded`: [B, A, no]
/// (Detect::decode of the same levels); `height`: [B] metres per image (the
/// height head, gradient kept) or undefined for the nominal height;
/// `logit_offset`: [B, A] added to the correction logit where the prior
/// exists (the polar term, model.prior_polar) or undefined.
std::vector<torch::Tensor> apply_geo_prior(const std::vector<torch::Tensor>& levels, const torch::Tensor& decoded,
                                           const GeoPriorImpl& prior, const GeoPriorHeadOptions& o,
                                           int64_t in_h, int64_t in_w, const torch::Tensor& height = {},
                                           const torch::Tensor& logit_offset = {});

/// Zero the distance rows (weights and bias) of a 1×1 conv whose output is
/// [na × no], so that o = 0 at initialisation (d = d_prior at step 0).
void zero_distance_rows(torch::nn::Conv2dImpl& conv, int64_t na, int64_t no, int64_t channel);

}  // namespace omnidist::model
