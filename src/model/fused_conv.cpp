#include "omnidist/model/fused_conv.hpp"

#include <ATen/record_function.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdlib>
#include <map>
#include <mutex>
#include <tuple>
#include <vector>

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

void onednn::append_activation(dnnl::post_ops& po, Activation::Kind kind, double slope) {
  switch (kind) {
    case Activation::kIdentity: break;
    case Activation::kSiLU: po.append_eltwise(1.f, dnnl::algorithm::eltwise_swish, 1.f, 0.f); break;
    case Activation::kReLU: po.append_eltwise(1.f, dnnl::algorithm::eltwise_relu, 0.f, 0.f); break;
    case Activation::kLeakyReLU:
      po.append_eltwise(1.f, dnnl::algorithm::eltwise_relu, static_cast<float>(slope), 0.f);
      break;
  }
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
  const void *weight_ptr = nullptr, *bias_ptr = nullptr;
  int64_t weight_version = -1, bias_version = -1;
  at::ScalarType dtype = at::kFloat;
  Activation::Kind act_kind = Activation::kIdentity;
  double act_slope = 0;
  torch::Tensor bias_f32;  ///< fp32 copy (oneDNN adds bias in fp32 for bf16 too)
  dnnl::memory bias;       ///< bias_f32 as oneDNN memory; empty without a bias
  std::map<std::tuple<int64_t, int64_t, int64_t, int64_t>, Entry> entries;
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

int64_t version_of(const torch::Tensor& t) { return !t.defined() || t.is_inference() ? 0 : t._version(); }

// Drops the cached primitives when the weights, the bias, the dtype or the
// activation differ from what they were built from.
void refresh_state(State& st, const torch::nn::Conv2dImpl& conv, at::ScalarType dtype, const Activation& act) {
  using md = dnnl::memory::desc;
  using tag = dnnl::memory::format_tag;
  const auto& w = conv.weight;
  const auto& b = conv.bias;
  const void* bias_ptr = b.defined() ? b.data_ptr() : nullptr;
  if (st.weight_ptr != w.data_ptr() || st.weight_version != version_of(w) || st.bias_ptr != bias_ptr ||
      st.bias_version != version_of(b) || st.dtype != dtype || st.act_kind != act.kind || st.act_slope != act.slope) {
    st.entries.clear();
    st.reordered.clear();
    st.weight_ptr = w.data_ptr();
    st.weight_version = version_of(w);
    st.bias_ptr = bias_ptr;
    st.bias_version = version_of(b);
    st.dtype = dtype;
    st.act_kind = act.kind;
    st.act_slope = act.slope;
    st.bias_f32 = b.defined() ? b.detach().to(at::kFloat).contiguous() : torch::Tensor();
    st.bias = b.defined() ? dnnl::memory(md({conv.options.out_channels()}, dnnl::memory::data_type::f32, tag::a),
                                         cpu_engine(), st.bias_f32.data_ptr())
                          : dnnl::memory();
  }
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
  const auto& o = conv.options;
  const auto k = *o.kernel_size(), s = *o.stride(), d = *o.dilation();
  const auto pad = compat::conv_padding(o);
  const int64_t n = x.size(0), c = x.size(1), h = x.size(2), wd = x.size(3);
  State::Entry e;
  const int64_t oc = o.out_channels();
  int64_t oh = h, ow = wd;
  conv2d_flops(conv, oh, ow);  // the output size, as the FLOP count computes it
  e.out_dims = {n, oc, oh, ow};
  const auto dt = dnnl_type(x.scalar_type());
  e.src_md = md({n, c, h, wd}, dt, tag::nhwc);
  e.dst_md = md({n, oc, oh, ow}, dt, tag::nhwc);
  const md wei_any({oc, c, k[0], k[1]}, dt, tag::any);
  const md bias_md = st.bias ? st.bias.get_desc() : md();
  dnnl::primitive_attr attr = activation_attr(act);
  try {
    dnnl::convolution_forward::desc desc(dnnl::prop_kind::forward_inference, dnnl::algorithm::convolution_direct,
                                         e.src_md, wei_any, bias_md, e.dst_md, {s[0], s[1]},
                                         {d[0] - 1, d[1] - 1}, {pad[0], pad[1]}, {pad[0], pad[1]});
    dnnl::convolution_forward::primitive_desc pd(desc, attr, cpu_engine());
    const std::string impl = pd.impl_info_str();
    e.usable = impl.rfind("ref", 0) != 0;  // oneDNN's reference kernels are far slower than LibTorch's
    spdlog::debug("fused conv {}x{}x{}x{} -> {} k{}: oneDNN {}{}", n, c, h, wd, oc, k[0], impl,
                  e.usable ? "" : " (not used)");
    if (e.usable) {
      e.prim = dnnl::convolution_forward(pd);
      e.weights = reordered_weights(st, pd, conv.weight, {oc, c, k[0], k[1]}, dt);
    }
  } catch (const dnnl::error& err) {
    spdlog::debug("fused conv {}x{}x{}x{} -> {} k{}: oneDNN refused ({})", n, c, h, wd, oc, k[0], err.what());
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

  auto key = std::make_tuple(x.size(0), x.size(1), x.size(2), x.size(3));
  auto it = st.entries.find(key);
  if (it == st.entries.end()) {
    State::Entry e = make_entry(st, x, conv, act);
    if (st.entries.size() >= 16) {  // bounded: eval sizes vary with rect batches
      st.entries.clear();
      st.reordered.clear();
    }
    it = st.entries.emplace(key, std::move(e)).first;
  }
  const State::Entry& e = it->second;
  if (!e.usable) return {};
  return execute(e, st.bias, x);
}

#endif  // OMNIDIST_HAVE_ONEDNN

}  // namespace omnidist::model
