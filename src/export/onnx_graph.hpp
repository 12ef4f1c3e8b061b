#pragma once
// Small helper over onnx::GraphProto: unique value names, initializers from
// torch tensors (float32 or float16), nodes with attributes. Private to the
// export layer.
#include <onnx/onnx_pb.h>
#include <torch/torch.h>

#include <initializer_list>
#include <map>
#include <string>
#include <vector>

namespace omnidist::exporter {

struct Attr {
  std::string name;
  enum Kind { kInt, kFloat, kInts, kString } kind;
  int64_t i = 0;
  float f = 0;
  std::vector<int64_t> ints;
  std::string s;
  static Attr i64(std::string n, int64_t v) { return {std::move(n), kInt, v, 0.f, {}, {}}; }
  static Attr f32(std::string n, float v) { return {std::move(n), kFloat, 0, v, {}, {}}; }
  static Attr list(std::string n, std::vector<int64_t> v) { return {std::move(n), kInts, 0, 0.f, std::move(v), {}}; }
  static Attr str(std::string n, std::string v) { return {std::move(n), kString, 0, 0.f, {}, std::move(v)}; }
};

class GraphBuilder {
 public:
  GraphBuilder(onnx::GraphProto* g, bool fp16) : g_(g), fp16_(fp16) {}
  /// Float initializer in the graph's compute type (float16 when fp16).
  std::string weight(const std::string& name, const torch::Tensor& t);
  std::string scalar(const std::string& name, double v) { return weight(name, torch::tensor({float(v)})); }
  std::string ints(const std::string& name, const std::vector<int64_t>& v);
  std::string floats32(const std::string& name, const std::vector<float>& v);  ///< always float32
  /// One node; returns its (first) output name, `<name>` unless `out` is given.
  std::string node(const std::string& op, const std::vector<std::string>& inputs, const std::string& name,
                   const std::vector<Attr>& attrs = {}, const std::string& out = "");
  onnx::TensorProto_DataType compute_type() const {
    return fp16_ ? onnx::TensorProto_DataType_FLOAT16 : onnx::TensorProto_DataType_FLOAT;
  }
  onnx::GraphProto* graph() { return g_; }
  /// An initializer holding `t` as raw bytes of type `dt` (t's dtype must match it).
  std::string raw(const std::string& name, const torch::Tensor& t, onnx::TensorProto_DataType dt);

  /// int8 QDQ export: the input scale of each int8 convolution by module name
  /// (model/int8_model.hpp); nullptr: a float graph.
  void set_int8_scales(const std::map<std::string, float>* s) { int8_scales_ = s; }
  /// The input scale of the convolution of `module`, or 0 when it stays float.
  float int8_scale(const std::string& module) const;

 private:
  onnx::GraphProto* g_;
  bool fp16_;
  const std::map<std::string, float>* int8_scales_ = nullptr;
};

/// Conv(x) as TensorRT and ONNX Runtime run it in int8: x through
/// QuantizeLinear / DequantizeLinear with `input_scale` (int8, zero point 0),
/// the weights stored as int8 per output channel (max|w| / 127) behind a
/// DequantizeLinear (axis 0), the bias in float32 (onnx_qdq.cpp).
std::string qdq_conv2d(GraphBuilder& b, const std::string& x, const torch::nn::Conv2dImpl& c, const std::string& name,
                       float input_scale, const std::vector<Attr>& conv_attrs);

}  // namespace omnidist::exporter
