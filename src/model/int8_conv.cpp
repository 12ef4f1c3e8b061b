#include "omnidist/model/int8_conv.hpp"

#include <ATen/record_function.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdlib>
#include <mutex>

#include <fmt/ranges.h>

#include "omnidist/model/modules.hpp"
#include "omnidist/model/quantization.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "onednn_context.hpp"


namespace omnidist::model {

namespace {
std::atomic<bool>& enabled_flag() {
  static std::atomic<bool> on{onednn::switch_from_env("OMNIDIST_INT8")};
  return on;
}
}  // namespace

void set_int8_enabled(bool on) { enabled_flag().store(on); }
void Int8ConvCache::set_input_scale(float s) { input_scale_ = s > 0 ? s : 0.f; }
void Int8ConvCache::set_output_scale(float s) { output_scale_ = s > 0 ? s : 0.f; }

std::vector<float> Int8ConvCache::weight_scales(const torch::nn::Conv2dImpl& conv) {
  auto w = conv.weight.detach().to(torch::kFloat).contiguous();
  return per_channel_scales(w.data_ptr<float>(), w.size(0), w.numel() / w.size(0));
}

torch::Tensor Int8ConvSlot::forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act,
                                    const std::function<torch::Tensor(const torch::Tensor&)>& fp32) {
  if (observe) observe(x);
  auto y = cache.try_forward(x, conv, act);
  if (y.defined()) return y;
  y = fp32(x.is_quantized() ? x.dequantize().contiguous(at::MemoryFormat::ChannelsLast) : x);
  if (cache.output_scale() > 0)
    y = at::quantize_per_tensor(y.to(at::kFloat), cache.output_scale(), 0, at::kQInt8)
            .contiguous(at::MemoryFormat::ChannelsLast);
  return y;
}

#ifndef OMNIDIST_HAVE_ONEDNN

std::string int8_unavailable_reason() {
  if (!enabled_flag().load()) return "int8 is switched off (OMNIDIST_INT8=0)";
  return "this build has no oneDNN headers (libdnnl-dev)";
}
struct Int8ConvCache::State {};
torch::Tensor Int8ConvCache::try_forward(const torch::Tensor&, const torch::nn::Conv2dImpl&, const Activation&) {
  return {};
}

#else  // OMNIDIST_HAVE_ONEDNN

namespace {

using onednn::cpu_engine;
using onednn::cpu_stream;

// Whether oneDNN picks a jit int8 kernel for a small 3×3 convolution here
// (below AVX2 it has only reference ones, slower than LibTorch's fp32).
bool cpu_has_int8_kernels() {
  static const bool ok = [] {
    using md = dnnl::memory::desc;
    using tag = dnnl::memory::format_tag;
    using dt = dnnl::memory::data_type;
    try {
      dnnl::convolution_forward::desc d(dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
                                        md({1, 32, 16, 16}, dt::s8, tag::nhwc), md({32, 32, 3, 3}, dt::s8, tag::any),
                                        md({32}, dt::f32, tag::a), md({1, 32, 16, 16}, dt::f32, tag::nhwc), {1, 1},
                                        {1, 1}, {1, 1});
      dnnl::convolution_forward::primitive_desc pd(d, cpu_engine());
      return std::string(pd.impl_info_str()).rfind("ref", 0) != 0;
    } catch (const dnnl::error&) {
      return false;
    }
  }();
  return ok;
}

}  // namespace

std::string int8_unavailable_reason() {
  if (!enabled_flag().load()) return "int8 is switched off (OMNIDIST_INT8=0)";
  if (!cpu_has_int8_kernels()) return "oneDNN has no fast int8 convolution for this CPU (it needs AVX2 or later)";
  return "";
}

struct Int8ConvCache::State {
  struct Entry {
    bool usable = false;
    dnnl::convolution_forward prim;
    dnnl::reorder quantize;  ///< fp32 → s8 of an fp32 input, scaled by 1 / input_scale
    dnnl::memory weights;    ///< s8, in the primitive's layout
    dnnl::memory::desc src_f32, src_s8, dst_md;
    std::array<int64_t, 4> out_dims{};
  };
  std::mutex mu;
  onednn::TensorStamp weight;
  float input_scale = 0, output_scale = 0;
  Activation::Kind act_kind = Activation::kIdentity;
  double act_slope = 0;
  std::vector<float> weight_scales, acc_scales;  ///< per output channel; acc_scales = input × weight scale
  torch::Tensor bias;  ///< fp32, divided by acc_scales (oneDNN 2 adds it to the accumulator before scaling)
  onednn::ShapeCache<Entry> entries;
};

namespace {

using State = Int8ConvCache::State;

// An s8 input of this cache: per-tensor qint8, zero point 0, the cache's scale.
bool is_s8_input(const torch::Tensor& x, float input_scale) {
  return x.scalar_type() == at::kQInt8 && x.qscheme() == at::kPerTensorAffine && x.q_zero_point() == 0 &&
         float(x.q_scale()) == input_scale;
}

bool handled(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, float input_scale) {
  if (at::GradMode::is_enabled() || compat::cpu_autocast_enabled() || !enabled_flag().load() || !cpu_has_int8_kernels())
    return false;
  const auto& w = conv.weight;
  if (x.dim() != 4 || !x.device().is_cpu() || !w.device().is_cpu() ||
      (x.scalar_type() != at::kFloat && !is_s8_input(x, input_scale)) || w.scalar_type() != at::kFloat ||
      !x.is_contiguous(at::MemoryFormat::ChannelsLast))
    return false;
  const auto& o = conv.options;
  return o.groups() == 1 && compat::conv_pads_zeros(o) && x.size(1) == o.in_channels();
}

// Drops the primitives when the weights, a scale or the activation changed.
void refresh_state(State& st, const torch::nn::Conv2dImpl& conv, float input_scale, float output_scale,
                   const Activation& act) {
  const auto w_now = onednn::TensorStamp::of(conv.weight);
  if (st.weight == w_now && st.input_scale == input_scale && st.output_scale == output_scale &&
      st.act_kind == act.kind && st.act_slope == act.slope)
    return;
  st.entries.clear();
  st.weight = w_now;
  st.input_scale = input_scale;
  st.output_scale = output_scale;
  st.act_kind = act.kind;
  st.act_slope = act.slope;
  st.weight_scales = Int8ConvCache::weight_scales(conv);
  const int64_t oc = conv.options.out_channels();
  st.acc_scales.resize(oc);
  for (int64_t i = 0; i < oc; ++i) st.acc_scales[i] = input_scale * st.weight_scales[i];
  auto b = conv.bias.defined() ? conv.bias.detach().to(at::kFloat) : torch::zeros({oc});
  st.bias = (b / torch::tensor(st.acc_scales)).contiguous();
}

// The accumulator scaled back to real values per output channel, then the
// activation; an s8 output is the activation's result times 1 / output
// scale (the eltwise post-op's own scale), rounded and saturated by the
// primitive's conversion to s8: requantisation in the same pass.
dnnl::primitive_attr conv_attr(const State& st) {
  dnnl::post_ops po;
  if (st.output_scale > 0) {
    const float inv = 1.f / st.output_scale;
    if (st.act_kind == Activation::kIdentity)
      po.append_eltwise(1.f, dnnl::algorithm::eltwise_linear, inv, 0.f);
    else
      onednn::append_activation(po, st.act_kind, st.act_slope, inv);
  } else {
    onednn::append_activation(po, st.act_kind, st.act_slope);
  }
  dnnl::primitive_attr attr;
  attr.set_output_scales(1 << 1, st.acc_scales);  // per output channel (dim 1 of nchw)
  attr.set_post_ops(po);
  return attr;
}

// The fp32 oihw weights quantized (1 / weight scale per output channel) by
// oneDNN's own reorder into the layout `pd` wants, with the compensation
// its s8-input kernels need.
dnnl::memory quantized_weights(const State& st, const dnnl::convolution_forward::primitive_desc& pd,
                               const torch::nn::Conv2dImpl& conv) {
  auto w = conv.weight.detach().contiguous();
  const dnnl::memory::dims dims(w.sizes().begin(), w.sizes().end());
  dnnl::memory user(dnnl::memory::desc(dims, dnnl::memory::data_type::f32, dnnl::memory::format_tag::oihw),
                    cpu_engine(), w.data_ptr());
  dnnl::memory out(pd.weights_desc(), cpu_engine());
  std::vector<float> inv(st.weight_scales.size());
  for (std::size_t i = 0; i < inv.size(); ++i) inv[i] = 1.f / st.weight_scales[i];
  dnnl::primitive_attr attr;
  attr.set_output_scales(1 << 0, inv);
  dnnl::reorder(dnnl::reorder::primitive_desc(user, out, attr)).execute(cpu_stream(), user, out);
  cpu_stream().wait();
  return out;
}

State::Entry make_entry(const State& st, const torch::Tensor& x, const torch::nn::Conv2dImpl& conv) {
  using md = dnnl::memory::desc;
  using tag = dnnl::memory::format_tag;
  using dt = dnnl::memory::data_type;
  const auto g = onednn::conv_geometry(x, conv);
  State::Entry e;
  e.out_dims = g.out_dims;
  e.src_f32 = md(g.src, dt::f32, tag::nhwc);
  e.src_s8 = md(g.src, dt::s8, tag::nhwc);
  e.dst_md = md(g.dst, st.output_scale > 0 ? dt::s8 : dt::f32, tag::nhwc);
  try {
    dnnl::convolution_forward::primitive_desc pd(
        onednn::conv_desc(g, e.src_s8, md(g.weights, dt::s8, tag::any), md({g.dst[1]}, dt::f32, tag::a), e.dst_md),
        conv_attr(st), cpu_engine());
    const std::string impl = pd.impl_info_str();
    e.usable = onednn::fast_impl(impl);
    spdlog::debug("int8 conv {} -> {} k{} ({} out): oneDNN {}{}", fmt::join(g.src, "x"), g.dst[1], g.weights[2],
                  st.output_scale > 0 ? "s8" : "fp32", impl, e.usable ? "" : " (not used)");
    if (!e.usable) return e;
    e.prim = dnnl::convolution_forward(pd);
    e.weights = quantized_weights(st, pd, conv);
    dnnl::primitive_attr qa;
    qa.set_output_scales(0, {1.f / st.input_scale});
    e.quantize = dnnl::reorder(dnnl::reorder::primitive_desc(cpu_engine(), e.src_f32, cpu_engine(), e.src_s8, qa));
  } catch (const dnnl::error& err) {
    spdlog::debug("int8 conv {} -> {} k{}: oneDNN refused ({})", fmt::join(g.src, "x"), g.dst[1], g.weights[2],
                  err.what());
    e.usable = false;
  }
  return e;
}

// The s8 codes of `x`: an s8 input as it is, an fp32 one quantized.
// Convolutions that read the same fp32 tensor with the same scale (an ELAN
// block's branches) share its quantized copy: the last few are remembered.
torch::Tensor quantized_input(const State::Entry& e, const torch::Tensor& x, float scale) {
  if (x.is_quantized()) return x;
  struct Recent {
    torch::Tensor src, q;
    int64_t version;
    float scale;
  };
  thread_local std::vector<Recent> recent;
  const int64_t v = onednn::version_of(x);
  for (const auto& r : recent)
    if (r.src.unsafeGetTensorImpl() == x.unsafeGetTensorImpl() && r.version == v && r.scale == scale) return r.q;
  auto q = at::empty(x.sizes(), x.options().dtype(at::kChar).memory_format(at::MemoryFormat::ChannelsLast));
  dnnl::memory src(e.src_f32, cpu_engine(), x.data_ptr()), dst(e.src_s8, cpu_engine(), q.data_ptr());
  e.quantize.execute(cpu_stream(), src, dst);
  if (recent.size() >= 2) recent.erase(recent.begin());
  recent.push_back({x, q, v, scale});
  return q;
}

torch::Tensor execute(const State::Entry& e, const State& st, const torch::Tensor& x) {
  RECORD_FUNCTION("omnidist::int8_conv", std::vector<c10::IValue>());
  const auto q = quantized_input(e, x, st.input_scale);
  const auto cl = at::MemoryFormat::ChannelsLast;
  const at::IntArrayRef sizes(e.out_dims.data(), e.out_dims.size());
  auto y = st.output_scale > 0
               ? at::_empty_affine_quantized(sizes, x.options().dtype(at::kQInt8), st.output_scale, 0, cl)
               : at::empty(sizes, x.options().dtype(at::kFloat).memory_format(cl));
  dnnl::memory src(e.src_s8, cpu_engine(), q.data_ptr()), dst(e.dst_md, cpu_engine(), y.data_ptr());
  dnnl::memory bias(dnnl::memory::desc({e.out_dims[1]}, dnnl::memory::data_type::f32, dnnl::memory::format_tag::a),
                    cpu_engine(), st.bias.data_ptr());
  e.prim.execute(cpu_stream(),
                 {{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, e.weights}, {DNNL_ARG_BIAS, bias}, {DNNL_ARG_DST, dst}});
  cpu_stream().wait();
  return y;
}

}  // namespace

torch::Tensor Int8ConvCache::try_forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv,
                                         const Activation& act) {
  if (!active() || !handled(x, conv, input_scale_)) return {};
  if (!state_) state_ = std::make_shared<State>();
  State& st = *state_;
  std::lock_guard<std::mutex> lock(st.mu);
  refresh_state(st, conv, input_scale_, output_scale_, act);
  const State::Entry& e = st.entries.find_or_make(x, [&] { return make_entry(st, x, conv); }, [] {});
  if (!e.usable) return {};
  return execute(e, st, x);
}

#endif  // OMNIDIST_HAVE_ONEDNN

}  // namespace omnidist::model
