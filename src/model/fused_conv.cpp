#include "omnidist/model/fused_conv.hpp"

#include <ATen/record_function.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdlib>
#include <mutex>
#include <vector>

#include <fmt/ranges.h>

#include "omnidist/model/modules.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "onednn_context.hpp"


namespace omnidist::model {

namespace {
std::atomic<bool>& enabled_flag() {
  static std::atomic<bool> on{onednn::switch_from_env("OMNIDIST_FUSED_CONV")};
  return on;
}
}  // namespace

bool fused_conv_available() {
#ifdef OMNIDIST_HAVE_ONEDNN
  return true;
#else
  return false;
#endif
}

bool fused_conv_enabled() { return fused_conv_available() && enabled_flag().load(); }
void set_fused_conv_enabled(bool on) { enabled_flag().store(on); }

#ifndef OMNIDIST_HAVE_ONEDNN

std::string fused_conv_status() { return "fused conv+activation: not built (no oneDNN headers; libdnnl-dev)"; }

struct FusedConvCache::State {};
torch::Tensor FusedConvCache::try_forward(const torch::Tensor&, const torch::nn::Conv2dImpl&, const Activation&) {
  return {};
}

#else  // OMNIDIST_HAVE_ONEDNN

std::string fused_conv_status() {
  const auto* v = dnnl::version();
  return fmt::format("fused conv+activation: oneDNN {}.{}.{} post-ops, {}", v->major, v->minor, v->patch,
                     fused_conv_enabled() ? "on" : "off (OMNIDIST_FUSED_CONV=0)");
}

dnnl::engine& onednn::cpu_engine() {
  static dnnl::engine e(dnnl::engine::kind::cpu, 0);
  return e;
}

dnnl::stream& onednn::cpu_stream() {
  thread_local dnnl::stream s(cpu_engine());
  return s;
}

void onednn::append_activation(dnnl::post_ops& po, Activation::Kind kind, double slope, float scale) {
  switch (kind) {
    case Activation::kIdentity: break;
    case Activation::kSiLU: po.append_eltwise(scale, dnnl::algorithm::eltwise_swish, 1.f, 0.f); break;
    case Activation::kReLU: po.append_eltwise(scale, dnnl::algorithm::eltwise_relu, 0.f, 0.f); break;
    case Activation::kLeakyReLU:
      po.append_eltwise(scale, dnnl::algorithm::eltwise_relu, static_cast<float>(slope), 0.f);
      break;
  }
}

onednn::ConvGeometry onednn::conv_geometry(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv) {
  const auto& o = conv.options;
  const auto k = *o.kernel_size(), s = *o.stride(), d = *o.dilation();
  const auto pad = compat::conv_padding(o);
  const int64_t n = x.size(0), c = x.size(1), oc = o.out_channels();
  int64_t oh = x.size(2), ow = x.size(3);
  conv2d_flops(conv, oh, ow);  // the output size, as the FLOP count computes it
  ConvGeometry g;
  g.src = {n, c, x.size(2), x.size(3)};
  g.weights = {oc, c, k[0], k[1]};
  g.dst = {n, oc, oh, ow};
  g.strides = {s[0], s[1]};
  g.dilates = {d[0] - 1, d[1] - 1};
  g.pads = {pad[0], pad[1]};
  g.out_dims = {n, oc, oh, ow};
  return g;
}

dnnl::convolution_forward::desc onednn::conv_desc(const ConvGeometry& g, const dnnl::memory::desc& src,
                                                  const dnnl::memory::desc& weights, const dnnl::memory::desc& bias,
                                                  const dnnl::memory::desc& dst) {
  return dnnl::convolution_forward::desc(dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct, src,
                                         weights, bias, dst, g.strides, g.dilates, g.pads, g.pads);
}

namespace {

using onednn::cpu_engine;
using onednn::cpu_stream;

dnnl::memory::data_type dnnl_type(at::ScalarType t) {
  return t == at::kBFloat16 ? dnnl::memory::data_type::bf16 : dnnl::memory::data_type::f32;
}

}  // namespace

struct FusedConvCache::State {
  struct Entry {
    bool usable = false;  ///< false: oneDNN has only a reference kernel here
    dnnl::convolution_forward prim;
    dnnl::memory weights;  ///< reordered into the primitive's layout
    dnnl::memory::desc src_md, dst_md;
    std::array<int64_t, 4> out_dims{};
  };
  std::mutex mu;
  // What the entries were built from; a change drops them all.
  onednn::TensorStamp weight, bias_stamp;
  at::ScalarType dtype = at::kFloat;
  Activation::Kind act_kind = Activation::kIdentity;
  double act_slope = 0;
  torch::Tensor bias_f32;  ///< fp32 copy (oneDNN adds bias in fp32 for bf16 too)
  dnnl::memory bias;       ///< bias_f32 as oneDNN memory; empty without a bias
  onednn::ShapeCache<Entry> entries;
  /// Reordered weights by layout: input shapes whose primitives want the
  /// same layout share one copy (eval's rectangular batches vary the shape).
  std::vector<dnnl::memory> reordered;
};

namespace {

using State = FusedConvCache::State;

// The calls try_forward hands to oneDNN (the header lists why not the others).
bool handled(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv) {
  if (!fused_conv_enabled() || at::GradMode::is_enabled() || compat::cpu_autocast_enabled()) return false;
  const auto& w = conv.weight;
  const auto dtype = x.scalar_type();
  if (x.dim() != 4 || !x.device().is_cpu() || !w.device().is_cpu() || w.scalar_type() != dtype ||
      (dtype != at::kFloat && dtype != at::kBFloat16) || !x.is_contiguous(at::MemoryFormat::ChannelsLast))
    return false;
  const auto& o = conv.options;
  if (o.groups() != 1 || !compat::conv_pads_zeros(o)) return false;
  return x.size(1) == o.in_channels();
}

// Drops the cached primitives when the weights, the bias, the dtype or the
// activation differ from what they were built from.
void refresh_state(State& st, const torch::nn::Conv2dImpl& conv, at::ScalarType dtype, const Activation& act) {
  using md = dnnl::memory::desc;
  using tag = dnnl::memory::format_tag;
  const auto& b = conv.bias;
  const auto w_now = onednn::TensorStamp::of(conv.weight), b_now = onednn::TensorStamp::of(b);
  if (st.weight == w_now && st.bias_stamp == b_now && st.dtype == dtype && st.act_kind == act.kind &&
      st.act_slope == act.slope)
    return;
  st.entries.clear();
  st.reordered.clear();
  st.weight = w_now;
  st.bias_stamp = b_now;
  st.dtype = dtype;
  st.act_kind = act.kind;
  st.act_slope = act.slope;
  st.bias_f32 = b.defined() ? b.detach().to(at::kFloat).contiguous() : torch::Tensor();
  st.bias = b.defined() ? dnnl::memory(md({conv.options.out_channels()}, dnnl::memory::data_type::f32, tag::a),
                                       cpu_engine(), st.bias_f32.data_ptr())
                        : dnnl::memory();
}

// The activation as an eltwise post-op of the convolution.
dnnl::primitive_attr activation_attr(const Activation& act) {
  dnnl::post_ops po;
  onednn::append_activation(po, act.kind, act.slope);
  dnnl::primitive_attr attr;
  attr.set_post_ops(po);
  return attr;
}

// The weights in the layout `pd` wants: a copy already reordered for another
// input shape, else a new reorder of the plain (oihw) weights.
dnnl::memory reordered_weights(State& st, const dnnl::convolution_forward::primitive_desc& pd, const torch::Tensor& w,
                               const dnnl::memory::dims& dims, dnnl::memory::data_type dt) {
  dnnl::memory weights;
  for (const auto& r : st.reordered)
    if (r.get_desc() == pd.weights_desc()) weights = r;
  if (weights) return weights;
  auto w_plain = w.detach().contiguous();  // oihw
  dnnl::memory user_w(dnnl::memory::desc(dims, dt, dnnl::memory::format_tag::oihw), cpu_engine(), w_plain.data_ptr());
  weights = dnnl::memory(pd.weights_desc(), cpu_engine());
  dnnl::reorder(user_w, weights).execute(cpu_stream(), user_w, weights);
  cpu_stream().wait();
  st.reordered.push_back(weights);
  return weights;
}

// The primitive for x's shape; not usable where oneDNN refuses the shape or
// has only a reference kernel for it.
State::Entry make_entry(State& st, const torch::Tensor& x, const torch::nn::Conv2dImpl& conv, const Activation& act) {
  using md = dnnl::memory::desc;
  using tag = dnnl::memory::format_tag;
  const auto g = onednn::conv_geometry(x, conv);
  State::Entry e;
  e.out_dims = g.out_dims;
  const auto dt = dnnl_type(x.scalar_type());
  e.src_md = md(g.src, dt, tag::nhwc);
  e.dst_md = md(g.dst, dt, tag::nhwc);
  const md bias_md = st.bias ? st.bias.get_desc() : md();
  try {
    dnnl::convolution_forward::primitive_desc pd(onednn::conv_desc(g, e.src_md, md(g.weights, dt, tag::any), bias_md,
                                                                   e.dst_md),
                                                 activation_attr(act), cpu_engine());
    const std::string impl = pd.impl_info_str();
    e.usable = onednn::fast_impl(impl);
    spdlog::debug("fused conv {} -> {} k{}: oneDNN {}{}", fmt::join(g.src, "x"), g.dst[1], g.weights[2], impl,
                  e.usable ? "" : " (not used)");
    if (e.usable) {
      e.prim = dnnl::convolution_forward(pd);
      e.weights = reordered_weights(st, pd, conv.weight, g.weights, dt);
    }
  } catch (const dnnl::error& err) {
    spdlog::debug("fused conv {} -> {} k{}: oneDNN refused ({})", fmt::join(g.src, "x"), g.dst[1], g.weights[2],
                  err.what());
    e.usable = false;
  }
  return e;
}

// act(conv(x)) by the entry's primitive, into a new channels-last tensor.
torch::Tensor execute(const State::Entry& e, const dnnl::memory& bias, const torch::Tensor& x) {
  RECORD_FUNCTION("omnidist::fused_conv", std::vector<c10::IValue>());
  auto y = at::empty({e.out_dims[0], e.out_dims[1], e.out_dims[2], e.out_dims[3]},
                     x.options().memory_format(at::MemoryFormat::ChannelsLast));
  dnnl::memory src(e.src_md, cpu_engine(), x.data_ptr());
  dnnl::memory dst(e.dst_md, cpu_engine(), y.data_ptr());
  std::unordered_map<int, dnnl::memory> args{{DNNL_ARG_SRC, src}, {DNNL_ARG_WEIGHTS, e.weights}, {DNNL_ARG_DST, dst}};
  if (bias) args.emplace(DNNL_ARG_BIAS, bias);
  e.prim.execute(cpu_stream(), args);
  cpu_stream().wait();
  return y;
}

}  // namespace

torch::Tensor FusedConvCache::try_forward(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv,
                                          const Activation& act) {
  if (!handled(x, conv)) return {};
  if (!state_) state_ = std::make_shared<State>();
  State& st = *state_;
  std::lock_guard<std::mutex> lock(st.mu);
  refresh_state(st, conv, x.scalar_type(), act);
  const State::Entry& e = st.entries.find_or_make(
      x, [&] { return make_entry(st, x, conv, act); }, [&] { st.reordered.clear(); });
  if (!e.usable) return {};
  return execute(e, st.bias, x);
}

#endif  // OMNIDIST_HAVE_ONEDNN

}  // namespace omnidist::model
