#include "onnx_graph.hpp"

#include "omnidist/core/error.hpp"

namespace omnidist::exporter {

std::string GraphBuilder::weight(const std::string& name, const torch::Tensor& t) {
  auto c = t.detach().to(torch::kCPU, fp16_ ? torch::kHalf : torch::kFloat).contiguous();
  auto* init = g_->add_initializer();
  init->set_name(name);
  init->set_data_type(compute_type());
  for (auto d : c.sizes()) init->add_dims(d);
  // raw_data is little-endian, as torch stores it on x86/ARM.
  init->set_raw_data(c.data_ptr(), c.numel() * c.element_size());
  return name;
}

std::string GraphBuilder::ints(const std::string& name, const std::vector<int64_t>& v) {
  auto* init = g_->add_initializer();
  init->set_name(name);
  init->set_data_type(onnx::TensorProto_DataType_INT64);
  init->add_dims(int64_t(v.size()));
  for (auto x : v) init->add_int64_data(x);
  return name;
}

std::string GraphBuilder::floats32(const std::string& name, const std::vector<float>& v) {
  auto* init = g_->add_initializer();
  init->set_name(name);
  init->set_data_type(onnx::TensorProto_DataType_FLOAT);
  init->add_dims(int64_t(v.size()));
  for (auto x : v) init->add_float_data(x);
  return name;
}

std::string GraphBuilder::node(const std::string& op, const std::vector<std::string>& inputs, const std::string& name,
                               const std::vector<Attr>& attrs, const std::string& out) {
  auto* n = g_->add_node();
  n->set_op_type(op);
  n->set_name(name);
  for (const auto& i : inputs) n->add_input(i);
  const std::string o = out.empty() ? name : out;
  n->add_output(o);
  for (const auto& a : attrs) {
    auto* p = n->add_attribute();
    p->set_name(a.name);
    switch (a.kind) {
      case Attr::kInt: p->set_type(onnx::AttributeProto_AttributeType_INT), p->set_i(a.i); break;
      case Attr::kFloat: p->set_type(onnx::AttributeProto_AttributeType_FLOAT), p->set_f(a.f); break;
      case Attr::kInts:
        p->set_type(onnx::AttributeProto_AttributeType_INTS);
        for (auto v : a.ints) p->add_ints(v);
        break;
      case Attr::kString: p->set_type(onnx::AttributeProto_AttributeType_STRING), p->set_s(a.s); break;
    }
  }
  return o;
}

}  // namespace omnidist::exporter
