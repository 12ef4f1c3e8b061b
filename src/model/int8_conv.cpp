#include "omnidist/model/int8_conv.hpp"

#include <ATen/record_function.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdlib>
#include <map>
#include <mutex>
#include <tuple>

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

std::vector<float> Int8ConvCache::weight_scales(const torch::nn::Conv2dImpl& conv) {
  auto w = conv.weight.detach().to(torch::kFloat).contiguous();
  return per_channel_scales(w.data_ptr<float>(), w.size(0), w.numel() / w.size(0));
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
    dnnl::reorder quantize;  ///< fp32 → s8 of the input, scaled by 1 / input_scale
    dnnl::memory weights;    ///< s8, in the primitive's layout
    dnnl::memory::desc src_f32, src_s8, dst_md;
    std::array<int64_t, 4> out_dims{};
  };
  std::mutex mu;
  const void* weight_ptr = nullptr;
  int64_t weight_version = -1;
  float input_scale = 0;
  Activation::Kind act_kind = Activation::kIdentity;
  double act_slope = 0;
  std::vector<float> weight_scales, output_scales;  ///< per output channel
  torch::Tensor bias;  ///< fp32, divided by the output scales (oneDNN 2 adds it before scaling)
  std::map<std::tuple<int64_t, int64_t, int64_t, int64_t>, Entry> entries;
};

namespace {

using State = Int8ConvCache::State;

bool handled(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv) {
  if (at::GradMode::is_enabled() || compat::cpu_autocast_enabled() || !enabled_flag().load() || !cpu_has_int8_kernels())
    return false;
  const auto& w = conv.weight;
  if (x.dim() != 4 || !x.device().is_cpu() || !w.device().is_cpu() || x.scalar_type() != at::kFloat ||
      w.scalar_type() != at::kFloat || !x.is_contiguous(at::MemoryFormat::ChannelsLast))
    return false;
  const auto& o = conv.options;
  return o.groups() == 1 && compat::conv_pads_zeros(o) && x.size(1) == o.in_channels();
}

int64_t version_of(const torch::Tensor& t) { return !t.defined() || t.is_inference() ? 0 : t._version(); }

// Drops the primitives when the weights, the scale or the activation changed.
void refresh_state(State& st, const torch::nn::Conv2dImpl& conv, float input_scale, const Activation& act) {
  const auto& w = conv.weight;
  if (st.weight_ptr == w.data_ptr() && st.weight_version == version_of(w) && st.input_scale == input_scale &&
      st.act_kind == act.kind && st.act_slope == act.slope)
    return;
  st.entries.clear();
  st.weight_ptr = w.data_ptr();
  st.weight_version = version_of(w);
  st.input_scale = input_scale;
  st.act_kind = act.kind;
  st.act_slope = act.slope;
  st.weight_scales = Int8ConvCache::weight_scales(conv);
  const int64_t oc = conv.options.out_channels();
  st.output_scales.resize(oc);
  for (int64_t i = 0; i < oc; ++i) st.output_scales[i] = input_scale * st.weight_scales[i];
  auto b = conv.bias.defined() ? conv.bias.detach().to(at::kFloat) : torch::zeros({oc});
  st.bias = (b / torch::tensor(st.output_scales)).contiguous();
}

dnnl::primitive_attr conv_attr(const State& st) {
  dnnl::post_ops po;
  onednn::append_activation(po, st.act_kind, st.act_slope);
  dnnl::primitive_attr attr;
  attr.set_output_scales(1 << 1, st.output_scales);  // per output channel (dim 1 of nchw)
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
  const auto& o = conv.options;
  const auto k = *o.kernel_size(), s = *o.stride(), d = *o.dilation();
  const auto pad = compat::conv_padding(o);
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), wd = x.size(3), oc = o.out_channels();
  State::Entry e;
  int64_t oh = h, ow = wd;
  conv2d_flops(conv, oh, ow);
  e.out_dims = {n, oc, oh, ow};
  e.src_f32 = md({n, c, h, wd}, dt::f32, tag::nhwc);
  e.src_s8 = md({n, c, h, wd}, dt::s8, tag::nhwc);
  e.dst_md = md({n, oc, oh, ow}, dt::f32, tag::nhwc);
  try {
    dnnl::convolution_forward::desc desc(dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
                                         e.src_s8, md({oc, c, k[0], k[1]}, dt::s8, tag::any), md({oc}, dt::f32, tag::a),
                                         e.dst_md, {s[0], s[1]}, {d[0] - 1, d[1] - 1}, {pad[0], pad[1]},
                                         {pad[0], pad[1]});
    dnnl::convolution_forward::primitive_desc pd(desc, conv_attr(st), cpu_engine());
    const std::string impl = pd.impl_info_str();
    e.usable = impl.rfind("ref", 0) != 0;
    spdlog::debug("int8 conv {}x{}x{}x{} -> {} k{}: oneDNN {}{}", n, c, h, wd, oc, k[0], impl,
                  e.usable ? "" : " (not used)");
    if (!e.usable) return e;
    e.prim = dnnl::convolution_forward(pd);
    e.weights = quantized_weights(st, pd, conv);
    dnnl::primitive_attr qa;
    qa.set_output_scales(0, {1.f / st.input_scale});
    e.quantize = dnnl::reorder(dnnl::reorder::primitive_desc(cpu_engine(), e.src_f32, cpu_engine(), e.src_s8, qa));
  } catch (const dnnl::error& err) {
    spdlog::debug("int8 conv {}x{}x{}x{} -> {} k{}: oneDNN refused ({})", n, c, h, wd, oc, k[0], err.what());
    e.usable = false;
  }
  return e;
}

// The s8 copy of `x`. Convolutions that read the same tensor with the same
// scale (an ELAN block's branches) share it: the last few are remembered.
torch::Tensor quantized_input(const State::Entry& e, const torch::Tensor& x, float scale) {
  struct Recent {
    torch::Tensor src, q;
    int64_t version;
    float scale;
  };
  thread_local std::vector<Recent> recent;
  const int64_t v = version_of(x);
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
  auto y = at::empty({e.out_dims[0], e.out_dims[1], e.out_dims[2], e.out_dims[3]},
                     x.options().memory_format(at::MemoryFormat::ChannelsLast));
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
  if (!active() || !handled(x, conv)) return {};
  if (!state_) state_ = std::make_shared<State>();
  State& st = *state_;
  std::lock_guard<std::mutex> lock(st.mu);
  refresh_state(st, conv, input_scale_, act);
  auto key = std::make_tuple(x.size(0), x.size(1), x.size(2), x.size(3));
  auto it = st.entries.find(key);
  if (it == st.entries.end()) {
    if (st.entries.size() >= 16) st.entries.clear();  // bounded: eval sizes vary with rect batches
    it = st.entries.emplace(key, make_entry(st, x, conv)).first;
  }
  if (!it->second.usable) return {};
  return execute(it->second, st, x);
}

#endif  // OMNIDIST_HAVE_ONEDNN

}  // namespace omnidist::model
