#pragma once
// The YOLOv7 detection loss with the paper's distance term (and a camera-height
// term): total = bs · (λ_box·L_box + λ_obj·L_obj + λ_cls·L_cls + λ_dist·L_dist
// + λ_h·L_h). Formulas in docs/training.md.
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/loss/assigner.hpp"
#include "omnidist/loss/distance_nll.hpp"
#include "omnidist/loss/loss_items.hpp"
#include "omnidist/loss/loss_weights.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist {
class Config;
}

namespace omnidist::loss {

struct YoloLossOptions {
  LossWeights weights;
  /// The trained model's options: its anchor layout (model::anchor_layout),
  /// d_max, dist_norm, camera_height, h_max are the loss's too.
  model::YoloOptions model = model::YoloOptions().nc(1);
  bool ota = true;
  double anchor_t = 4.0;
  double cls_pw = 1.0, obj_pw = 1.0;
  double fl_gamma = 0.0;         ///< > 0: focal loss (alpha 0.25)
  double label_smoothing = 0.0;
  double gr = 1.0;               ///< objectness target = (1−gr) + gr·IoU
  std::vector<double> balance;   ///< per level; empty = YOLOv7's: {4, 1, 0.4} for 3 levels, else {4, 1, 0.25, 0.06, 0.02}
  /// With a distance-scale head (model.distance_uncertainty): how the NLL
  /// trains the mean (loss/distance_nll.hpp) and β-NLL's β.
  DistanceNllMode dist_nll = DistanceNllMode::kDetached;
  double dist_nll_beta = 0.5;

  /// The `hyp.*` loss settings and gains for a model with these options, `nl`
  /// head levels and `imgsz` input (ConfigError naming the key for bad values).
  static YoloLossOptions from_config(const Config& cfg, const model::YoloOptions& model, int nl, int imgsz);
};

struct LossResult {
  torch::Tensor total;  ///< scalar, × batch size (as YOLOv7), with gradient
  torch::Tensor items;  ///< [LossItems::kCount] detached, in LossItems::names() order (weighted, per image)
  int64_t n_matched = 0;
};

class YoloLoss {
 public:
  /// anchors_px: [nl, na, 2] in pixels; strides per level.
  YoloLoss(YoloLossOptions opt, torch::Tensor anchors_px, std::vector<int64_t> strides);
  /// levels: raw [B, na, ny, nx, no] (no = the layout's); targets [N,7] (img, cls, cx, cy, w, h
  /// normalised, distance m or −1); height_logit [B] (or undefined);
  /// heights [B] metres (−1 unknown) (or undefined).
  LossResult operator()(const std::vector<torch::Tensor>& levels, const torch::Tensor& targets,
                        const torch::Tensor& height_logit = {}, const torch::Tensor& heights = {}) const;
  const YoloLossOptions& options() const { return opt_; }

 private:
  torch::Tensor bce(const torch::Tensor& logits, const torch::Tensor& target, double pos_weight) const;
  YoloLossOptions opt_;
  torch::Tensor anchors_grid_;
  std::vector<int64_t> strides_;
};

}  // namespace omnidist::loss
