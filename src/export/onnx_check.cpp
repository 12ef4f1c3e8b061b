// Verification that does not trust the exporter: ONNX's own checker and
// strict shape inference over the serialized file.
#include <onnx/checker.h>
#include <onnx/onnx_pb.h>
#include <onnx/shape_inference/implementation.h>

#include <cstring>
#include <set>

#include "omnidist/core/error.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::exporter {
namespace {

void record(OnnxCheckReport& r, const onnx::ValueInfoProto& v) {
  std::vector<int64_t> dims;
  if (v.type().has_tensor_type() && v.type().tensor_type().has_shape())
    for (const auto& d : v.type().tensor_type().shape().dim()) dims.push_back(d.has_dim_value() ? d.dim_value() : -1);
  r.shapes[v.name()] = dims;
}

}  // namespace

OnnxCheckReport check_onnx(const std::string& bytes) {
  onnx::ModelProto mp;
  if (!mp.ParseFromString(bytes)) throw Error("ONNX: not a serialized ModelProto");
  try {
    onnx::checker::check_model(mp);
    onnx::ShapeInferenceOptions opt;
    opt.check_type = true;
    opt.error_mode = 1;  // throw on any inference error instead of skipping the node
    onnx::shape_inference::InferShapes(mp, onnx::OpSchemaRegistry::Instance(), opt);
  } catch (const std::exception& e) {
    throw Error(std::string("ONNX check failed: ") + e.what());
  }
  OnnxCheckReport r;
  r.ir_version = mp.ir_version();
  for (const auto& op : mp.opset_import())
    if (op.domain().empty() || op.domain() == "ai.onnx") r.opset = op.version();
  const auto& g = mp.graph();
  for (const auto& v : g.input()) r.inputs.push_back(v.name()), record(r, v);
  for (const auto& v : g.output()) r.outputs.push_back(v.name()), record(r, v);
  for (const auto& v : g.value_info()) record(r, v);
  std::set<std::string> ops;
  for (const auto& n : g.node()) ops.insert(n.op_type()), ++r.op_counts[n.op_type()];
  r.op_types.assign(ops.begin(), ops.end());
  for (const auto& p : mp.metadata_props()) r.metadata[p.key()] = p.value();
  return r;
}

std::map<std::string, torch::Tensor> onnx_initializers(const std::string& bytes) {
  onnx::ModelProto mp;
  if (!mp.ParseFromString(bytes)) throw Error("ONNX: not a serialized ModelProto");
  std::map<std::string, torch::Tensor> out;
  for (const auto& t : mp.graph().initializer()) {
    std::vector<int64_t> dims(t.dims().begin(), t.dims().end());
    torch::ScalarType st;
    switch (t.data_type()) {
      case onnx::TensorProto_DataType_FLOAT: st = torch::kFloat; break;
      case onnx::TensorProto_DataType_INT8: st = torch::kChar; break;
      case onnx::TensorProto_DataType_INT64: st = torch::kLong; break;
      default: continue;
    }
    auto x = torch::empty(dims, st);
    if (t.has_raw_data()) {
      OD_CHECK(t.raw_data().size() == size_t(x.numel() * x.element_size()), "ONNX: initializer ", t.name(), " size");
      std::memcpy(x.data_ptr(), t.raw_data().data(), t.raw_data().size());
    } else if (st == torch::kFloat) {
      OD_CHECK(t.float_data_size() == x.numel(), "ONNX: initializer ", t.name(), " size");
      std::copy(t.float_data().begin(), t.float_data().end(), x.data_ptr<float>());
    } else if (st == torch::kLong) {
      OD_CHECK(t.int64_data_size() == x.numel(), "ONNX: initializer ", t.name(), " size");
      std::copy(t.int64_data().begin(), t.int64_data().end(), x.data_ptr<int64_t>());
    } else {
      continue;
    }
    out[t.name()] = x;
  }
  return out;
}

OnnxCheckReport check_onnx_file(const std::string& path) {
  const auto b = model::read_bytes(path);
  try {
    return check_onnx(std::string(b.begin(), b.end()));
  } catch (const Error& e) {
    throw InputError(path, 0, e.what());
  }
}

}  // namespace omnidist::exporter
