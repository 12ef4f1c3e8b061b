#pragma once
// YOLOv7 built from the official YAML schema, with E extra outputs per anchor
// (distance first) and an optional per-image camera-height head.
//
//   Yolo net(YoloOptions("configs/models/yolov7-tiny.yaml").nc(1));
//   net->eval();
//   auto out = net->forward(torch::zeros({1, 3, 640, 640}));
//   // out.decoded: [1, 25200, 5 + 1 + 1]: cx cy w h (px), obj, cls, distance (m)
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/model/anchor_layout.hpp"
#include "omnidist/model/detect.hpp"
#include "omnidist/model/geo_prior.hpp"
#include "omnidist/model/head_options.hpp"
#include "omnidist/model/model_spec.hpp"

namespace omnidist::model {

/// What the model outputs and how: the architecture YAML, the class count,
/// which extra outputs exist, and their settings (model/head_options.hpp).
struct YoloOptions {
  explicit YoloOptions(std::string cfg = "") : cfg_(std::move(cfg)) {}
  TORCH_ARG(std::string, cfg);          ///< model YAML (path or name under configs/models/)
  TORCH_ARG(int, nc) = 80;              ///< overrides the YAML's nc
  TORCH_ARG(bool, distance) = true;     ///< one extra output per anchor
  TORCH_ARG(bool, camera_height) = false;  ///< one per-image output
  TORCH_ARG(DistanceHeadOptions, distance_head);
  TORCH_ARG(HeightHeadOptions, height_head);
};

/// The per-anchor outputs a model with these options has.
AnchorLayout anchor_layout(const YoloOptions& o);

struct ModelOutput {
  std::vector<torch::Tensor> levels;  ///< always: raw logits, level i [B, na, ny, nx, no]
  torch::Tensor decoded;              ///< eval only: [B, A, no]: cx,cy,w,h px, obj, cls (σ), distance m, distance scale b
  torch::Tensor height_logit;         ///< [B] raw; defined iff camera_height
  torch::Tensor height_m;             ///< eval only: σ(logit)·h_max
};

/// ConfigError-free check of the distance-head options (omnidist::Error on a bad value).
void check_geo_prior_options(const YoloOptions& o);

/// The tensor forms of normalize_distance / denormalize_distance (model/head_options.hpp).
torch::Tensor normalize_distance(const torch::Tensor& d, const DistanceHeadOptions& o);
torch::Tensor denormalize_distance(const torch::Tensor& y, const DistanceHeadOptions& o);

/// One row of the model: what the builder made from a YAML row.
struct LayerInfo {
  enum Kind { kConv, kConcat, kMP, kSP, kSPPCSPC, kRepConv, kUpsample, kDetect, kSequential };
  Kind kind;
  std::vector<int> from;  ///< absolute indices; -1 = the network input
  int number = 1;
  std::string module;     ///< as in the YAML
  std::string args;       ///< resolved args, for the layer table
  int64_t c2 = 0;         ///< output channels
  double stride = 1;      ///< output stride w.r.t. the input image
};

class YoloImpl : public torch::nn::Cloneable<YoloImpl> {
 public:
  explicit YoloImpl(YoloOptions o);
  void reset() override;
  ModelOutput forward(torch::Tensor x);

  int nc() const { return options_.nc(); }
  const AnchorLayout& layout() const { return layout_; }
  int num_extras() const { return int(layout_.num_extras()); }
  int no() const { return int(layout_.no()); }
  std::vector<int64_t> strides() const;
  torch::Tensor anchors() const;  ///< [nl, na, 2] in pixels
  int na() const;
  int nl() const;
  /// Conv+BN folding, RepConv → rbr_reparam, IDetect implicit → m. Eval use only.
  void fuse();
  bool fused() const { return fused_; }
  const YoloOptions& options() const { return options_; }
  const ModelSpec& spec() const { return spec_; }
  const std::vector<LayerInfo>& layers() const { return layers_; }
  Detect detect() const;
  std::string summary() const;  ///< layer table (index, from, n, params, module, args)
  int64_t num_parameters() const;
  /// Analytic conv FLOPs (2·Cin/g·k²·Cout·Hout·Wout summed) at imgsz×imgsz, in 1e9.
  double gflops(int imgsz) const;
  void pretty_print(std::ostream& os) const override;

  torch::nn::ModuleList model{nullptr};          ///< names model.<i>.*, as official
  torch::nn::Sequential height_head{nullptr};    ///< defined iff camera_height
  GeoPrior geo_prior{nullptr};                   ///< defined iff distance_head == geometric_prior
  torch::nn::Sequential prior_polar_head{nullptr};  ///< defined iff prior_polar: 4 → 16 → 1
  /// Give the geometric prior its calibration (engine/geo_prior_setup.hpp builds the table).
  void set_geo_prior(const GeoPriorTable& t);

 private:
  void build();
  void build_geo_prior();  // model/yolo_geo_prior.cpp
  void init_distance_scale_rows();
  std::vector<torch::Tensor> apply_prior(const std::vector<torch::Tensor>& levels, int64_t in_h, int64_t in_w,
                                         const torch::Tensor& height_logit) const;
  YoloOptions options_;
  AnchorLayout layout_;
  ModelSpec spec_;
  std::vector<LayerInfo> layers_;
  std::vector<bool> save_;
  int detect_index_ = -1;
  int height_source_ = -1;  ///< deepest backbone layer
  bool fused_ = false;
};
TORCH_MODULE(Yolo);

}  // namespace omnidist::model
