// The QDQ form of an int8 convolution (onnx_graph.hpp qdq_conv2d). The codes
// are the ones OmniDist's own int8 path computes: weights rounded half to
// even at max|w| / 127 per output channel, activations at the calibrated
// scale (model/quantization.hpp).
#include <cmath>

#include "omnidist/core/error.hpp"
#include "omnidist/model/int8_conv.hpp"
#include "omnidist/model/quantization.hpp"
#include "onnx_graph.hpp"

namespace omnidist::exporter {

std::string GraphBuilder::raw(const std::string& name, const torch::Tensor& t, onnx::TensorProto_DataType dt) {
  auto c = t.detach().to(torch::kCPU).contiguous();
  auto* init = g_->add_initializer();
  init->set_name(name);
  init->set_data_type(dt);
  for (auto d : c.sizes()) init->add_dims(d);
  init->set_raw_data(c.data_ptr(), c.numel() * c.element_size());
  return name;
}

float GraphBuilder::int8_scale(const std::string& module) const {
  if (!int8_scales_) return 0.f;
  auto it = int8_scales_->find(module);
  return it == int8_scales_->end() ? 0.f : it->second;
}

std::string qdq_conv2d(GraphBuilder& b, const std::string& x, const torch::nn::Conv2dImpl& c, const std::string& name,
                       float input_scale, const std::vector<Attr>& conv_attrs) {
  OD_CHECK(input_scale > 0 && std::isfinite(input_scale), "export: int8 input scale of ", name, " is not positive");
  const auto w = c.weight.detach().to(torch::kFloat).contiguous();
  const auto scales = model::Int8ConvCache::weight_scales(c);
  const auto ws = torch::tensor(scales);
  const auto wq = (w / ws.reshape({-1, 1, 1, 1})).round().clamp(-128, 127).to(torch::kChar);
  using DT = onnx::TensorProto_DataType;
  const auto zero = torch::zeros({}, torch::kChar);
  const auto xs = b.raw(name + ".input_scale", torch::tensor(input_scale), DT::TensorProto_DataType_FLOAT);
  const auto xz = b.raw(name + ".input_zero_point", zero, DT::TensorProto_DataType_INT8);
  auto xq = b.node("QuantizeLinear", {x, xs, xz}, name + ".input_q");
  auto xdq = b.node("DequantizeLinear", {xq, xs, xz}, name + ".input_dq");
  const auto wqn = b.raw(name + ".weight_int8", wq, DT::TensorProto_DataType_INT8);
  const auto wsn = b.raw(name + ".weight_scale", ws, DT::TensorProto_DataType_FLOAT);
  const auto wzn = b.raw(name + ".weight_zero_point", torch::zeros({w.size(0)}, torch::kChar), DT::TensorProto_DataType_INT8);
  auto wdq = b.node("DequantizeLinear", {wqn, wsn, wzn}, name + ".weight_dq", {Attr::i64("axis", 0)});
  const auto bias = b.raw(name + ".bias", c.bias.detach().to(torch::kFloat), DT::TensorProto_DataType_FLOAT);
  return b.node("Conv", {xdq, wdq, bias}, name, conv_attrs);
}

}  // namespace omnidist::exporter
