#include "omnidist/model/yolo.hpp"

#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::model {
namespace nn = torch::nn;

// ------------------------------------------------------------- distance
AnchorLayout anchor_layout(const YoloOptions& o) {
  return AnchorLayout::of(o.nc(), o.distance(), o.distance_head().uncertainty());
}

torch::Tensor normalize_distance(const torch::Tensor& d, const DistanceHeadOptions& o) {
  if (o.norm() == DistanceNorm::kLog) return torch::log(d + 1.0) / std::log(o.d_max() + 1.0);
  return d / o.d_max();
}
torch::Tensor denormalize_distance(const torch::Tensor& y, const DistanceHeadOptions& o) {
  if (o.norm() == DistanceNorm::kLog) return torch::exp(y * std::log(o.d_max() + 1.0)) - 1.0;
  return y * o.d_max();
}

// ------------------------------------------------------------- forward
namespace {
/// The dtype a layer computes in (its weights'), Undefined for layers
/// without weights (Concat, MP, SP, Upsample) and for Detect, which casts
/// its inputs itself.
torch::ScalarType layer_dtype(LayerInfo::Kind kind, nn::Module& mod) {
  switch (kind) {
    case LayerInfo::kConv: return mod.as<ConvImpl>()->conv->weight.scalar_type();
    case LayerInfo::kSPPCSPC: return mod.as<SPPCSPCImpl>()->cv1->conv->weight.scalar_type();
    case LayerInfo::kRepConv: {
      auto* r = mod.as<RepConvImpl>();
      return r->fused() ? r->rbr_reparam->weight.scalar_type() : r->rbr_dense->ptr<nn::Conv2dImpl>(0)->weight.scalar_type();
    }
    case LayerInfo::kSequential: {
      auto w = mod.parameters();
      return w.empty() ? torch::ScalarType::Undefined : w.front().scalar_type();
    }
    default: return torch::ScalarType::Undefined;
  }
}

void check_image_tensor(const torch::Tensor& x, int64_t max_stride) {
  OD_CHECK(x.dim() == 4 && x.size(1) == 3, "Yolo::forward: expected a B×3×H×W image tensor, got ", x.sizes());
  OD_CHECK(x.size(2) % max_stride == 0 && x.size(3) % max_stride == 0, "Yolo::forward: H and W must be multiples of ",
           max_stride, " (letterbox-pad the image), got ", x.size(2), "×", x.size(3));
}

// A concatenation of mixed inputs runs in the lower precision; autocast's
// own cat policy promotes, so under autocast the inputs stay as they are.
void cast_to_lowest_precision(std::vector<torch::Tensor>& xs) {
  if (compat::any_autocast_enabled()) return;
  auto low = xs.front().scalar_type();
  for (const auto& t : xs)
    if (t.scalar_type() != torch::kFloat) low = t.scalar_type();
  for (auto& t : xs)
    if (t.scalar_type() != low) t = t.to(low);
}

// One layer on its inputs (`in(j)`: layer j's output in this layer's dtype).
// The detection head writes out.levels and leaves `cur` as it was.
template <class Input>
void run_layer(const LayerInfo& info, nn::Module& mod, Input& in, torch::Tensor& cur, ModelOutput& out) {
  switch (info.kind) {
    case LayerInfo::kConv: cur = mod.as<ConvImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kRepConv: cur = mod.as<RepConvImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kSPPCSPC: cur = mod.as<SPPCSPCImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kMP: cur = mod.as<MPImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kSP: cur = mod.as<SPImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kUpsample: cur = mod.as<UpsampleImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kSequential: cur = mod.as<nn::SequentialImpl>()->forward(in(info.from[0])); break;
    case LayerInfo::kConcat: {
      std::vector<torch::Tensor> xs;
      for (int j : info.from) xs.push_back(in(j));
      cast_to_lowest_precision(xs);
      cur = mod.as<ConcatImpl>()->forward(xs);
      break;
    }
    case LayerInfo::kDetect: {
      std::vector<torch::Tensor> xs;
      for (int j : info.from) xs.push_back(in(j));
      out.levels = mod.as<DetectImpl>()->forward(xs);
      break;
    }
  }
}

// The loss and the decode run in fp32 whatever the network ran in (autocast
// or a bf16 model): logits are small tensors, the cast is cheap.
void outputs_to_fp32(ModelOutput& out) {
  for (auto& l : out.levels)
    if (l.scalar_type() != torch::kFloat) l = l.to(torch::kFloat);
  if (out.height_logit.defined() && out.height_logit.scalar_type() != torch::kFloat)
    out.height_logit = out.height_logit.to(torch::kFloat);
}
}  // namespace

ModelOutput YoloImpl::forward(torch::Tensor x) {
  const int L = int(layers_.size());
  check_image_tensor(x, int64_t(std::lround(detect()->options.strides().back())));
  // A model cast to bf16/fp16 for inference (set_compute_dtype) takes its
  // input in the first layer's dtype (fp32 where the stem stayed fp32); a
  // low-precision layer gets fp32 inputs cast down to its dtype (the stem's
  // end), and a concatenation of mixed inputs runs in the lower precision.
  if (auto w = model->ptr(0)->parameters(); !w.empty() && w.front().scalar_type() != x.scalar_type())
    x = x.to(w.front().scalar_type());
  std::vector<torch::Tensor> outs(L);
  const torch::Tensor input = x;
  torch::Tensor cur = x;
  ModelOutput out;
  for (int i = 0; i < L; ++i) {
    const LayerInfo& info = layers_[i];
    nn::Module* mod = model->ptr(i).get();
    const auto want = layer_dtype(info.kind, *mod);
    torch::Tensor cast;  // an fp32 input converted down to `want` (the stem's end)
    auto in = [&](int j) -> const torch::Tensor& {
      const torch::Tensor& t = j == i - 1 ? cur : (j < 0 ? input : outs[j]);
      // Only down-casts: fp32 weights with bf16 inputs is autocast's business.
      if (want == torch::ScalarType::Undefined || want == torch::kFloat || t.scalar_type() == want) return t;
      cast = t.to(want);
      return cast;
    };
    run_layer(info, *mod, in, cur, out);
    if (save_[i]) outs[i] = cur;
  }
  if (!height_head.is_empty()) {
    auto feat = outs[height_source_].mean({2, 3});
    if (auto w = height_head->parameters(); !w.empty() && w.front().scalar_type() != feat.scalar_type())
      feat = feat.to(w.front().scalar_type());  // the head stays fp32 in a bf16 model
    out.height_logit = height_head->forward(feat).squeeze(1);
  }
  outputs_to_fp32(out);
  if (!geo_prior.is_empty()) out.levels = apply_prior(out.levels, x.size(2), x.size(3), out.height_logit);
  if (!is_training()) {
    out.decoded = detect()->decode(out.levels);
    if (layout_.has(Extra::kDistance)) {
      auto d = out.decoded.narrow(-1, layout_.channel(Extra::kDistance), 1);
      d.copy_(denormalize_distance(d, options_.distance_head()).clamp(0.0, options_.distance_head().d_max()));
    }
    if (layout_.has(Extra::kDistanceScale)) {  // b = exp(s), s = min + (max − min)·σ
      auto b = out.decoded.narrow(-1, layout_.channel(Extra::kDistanceScale), 1);
      b.copy_((b * (kLogScaleMax - kLogScaleMin) + kLogScaleMin).exp());
    }
    if (out.height_logit.defined()) out.height_m = out.height_logit.sigmoid() * options_.height_head().h_max();
  }
  return out;
}

// ------------------------------------------------------------- accessors
Detect YoloImpl::detect() const {
  return Detect(std::dynamic_pointer_cast<DetectImpl>(model->ptr(detect_index_)));
}
std::vector<int64_t> YoloImpl::strides() const {
  std::vector<int64_t> s;
  for (double v : detect()->options.strides()) s.push_back(int64_t(std::lround(v)));
  return s;
}
torch::Tensor YoloImpl::anchors() const {
  auto d = detect();
  return d->anchor_grid.view({d->nl(), d->na(), 2}).clone();
}
int YoloImpl::na() const { return int(detect()->na()); }
int YoloImpl::nl() const { return int(detect()->nl()); }

int64_t YoloImpl::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

// ------------------------------------------------------------- fuse
void YoloImpl::fuse() {
  if (fused_) return;
  torch::NoGradGuard ng;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    auto mod = model->ptr(i);
    switch (layers_[i].kind) {
      case LayerInfo::kConv: std::dynamic_pointer_cast<ConvImpl>(mod)->fuse(); break;
      case LayerInfo::kRepConv: std::dynamic_pointer_cast<RepConvImpl>(mod)->fuse(); break;
      case LayerInfo::kSPPCSPC: std::dynamic_pointer_cast<SPPCSPCImpl>(mod)->fuse(); break;
      case LayerInfo::kDetect: std::dynamic_pointer_cast<DetectImpl>(mod)->fuse(); break;
      case LayerInfo::kSequential:
        for (auto& c : mod->children()) {
          if (auto* cv = c->as<ConvImpl>()) cv->fuse();
          if (auto* rc = c->as<RepConvImpl>()) rc->fuse();
        }
        break;
      default: break;
    }
  }
  fused_ = true;
}

void YoloImpl::pretty_print(std::ostream& os) const {
  os << "Yolo(cfg=" << options_.cfg() << ", nc=" << nc() << ", extras=" << num_extras()
     << (options_.camera_height() ? ", camera_height" : "") << (fused_ ? ", fused" : "") << ")";
}

}  // namespace omnidist::model
