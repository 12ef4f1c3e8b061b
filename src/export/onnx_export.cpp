// Model → ONNX graph. The model is fused first (Conv+BN folded, RepConv
// re-parameterised, IDetect implicit terms folded), so every conv is one
// ONNX Conv with a bias. The decode is laid out in 3-D ([B, A, no]) rather
// than the official 5-D view so that OpenCV's DNN importer runs it.
#include "omnidist/export/onnx_export.hpp"

#include <onnx/onnx_pb.h>

#include <cmath>
#include <set>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/version.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"
#include "onnx_graph.hpp"

namespace omnidist::exporter {
namespace {

using model::Activation;
using model::LayerInfo;
namespace nn = torch::nn;

std::string activation(GraphBuilder& b, const std::string& x, const Activation& a, const std::string& name) {
  switch (a.kind) {
    case Activation::kIdentity: return x;
    case Activation::kReLU: return b.node("Relu", {x}, name + ".relu");
    case Activation::kLeakyReLU: return b.node("LeakyRelu", {x}, name + ".leaky", {Attr::f32("alpha", float(a.slope))});
    case Activation::kSiLU: {  // x·σ(x): SiLU is not an ONNX op before opset 22 (nor in OpenCV 4.6)
      auto s = b.node("Sigmoid", {x}, name + ".sigmoid");
      return b.node("Mul", {x, s}, name + ".silu");
    }
  }
  throw Error("export: unknown activation");
}

// `input_scale` > 0: the int8 QDQ form (onnx_qdq.cpp).
std::string conv2d(GraphBuilder& b, const std::string& x, const nn::Conv2dImpl& c, const std::string& name,
                   float input_scale = 0) {
  OD_CHECK(c.bias.defined(), "export: conv ", name, " has no bias (the model was not fused)");
  const auto& o = c.options;
  const auto k = *o.kernel_size(), s = *o.stride(), d = *o.dilation();
  const auto pad = model::compat::conv_padding(o);
  const int64_t ph = pad[0], pw = pad[1];
  const std::vector<Attr> attrs = {Attr::list("kernel_shape", {k[0], k[1]}), Attr::list("strides", {s[0], s[1]}),
                                   Attr::list("pads", {ph, pw, ph, pw}), Attr::list("dilations", {d[0], d[1]}),
                                   Attr::i64("group", o.groups())};
  if (input_scale > 0) return qdq_conv2d(b, x, c, name, input_scale, attrs);
  return b.node("Conv", {x, b.weight(name + ".weight", c.weight), b.weight(name + ".bias", c.bias)}, name, attrs);
}

// Module names are the int8 calibration's (model/int8_model.hpp int8_sites).
std::string conv_block(GraphBuilder& b, const std::string& x, const model::ConvImpl& c, const std::string& name) {
  OD_CHECK(c.fused(), "export: ", name, " is not fused");
  return activation(b, conv2d(b, x, *c.conv, name + ".conv", b.int8_scale(name)), c.options.act(), name);
}

std::string repconv(GraphBuilder& b, const std::string& x, const model::RepConvImpl& r, const std::string& name) {
  OD_CHECK(r.fused(), "export: ", name, " is not re-parameterised");
  return activation(b, conv2d(b, x, *r.rbr_reparam, name + ".rbr_reparam", b.int8_scale(name)), r.options.act(), name);
}

std::string maxpool(GraphBuilder& b, const std::string& x, int64_t k, int64_t s, int64_t p, const std::string& name) {
  return b.node("MaxPool", {x}, name,
                {Attr::list("kernel_shape", {k, k}), Attr::list("strides", {s, s}), Attr::list("pads", {p, p, p, p})});
}

std::string sppcspc(GraphBuilder& b, const std::string& x, const model::SPPCSPCImpl& m, const std::string& name) {
  auto x1 = conv_block(b, x, *m.cv1, name + ".cv1");
  x1 = conv_block(b, x1, *m.cv3, name + ".cv3");
  x1 = conv_block(b, x1, *m.cv4, name + ".cv4");
  std::vector<std::string> parts{x1};
  for (auto k : m.options.k()) parts.push_back(maxpool(b, x1, k, 1, k / 2, name + ".m" + std::to_string(k)));
  auto y1 = b.node("Concat", parts, name + ".cat1", {Attr::i64("axis", 1)});
  y1 = conv_block(b, conv_block(b, y1, *m.cv5, name + ".cv5"), *m.cv6, name + ".cv6");
  auto y2 = conv_block(b, x, *m.cv2, name + ".cv2");
  return conv_block(b, b.node("Concat", {y1, y2}, name + ".cat2", {Attr::i64("axis", 1)}), *m.cv7, name + ".cv7");
}

std::string upsample(GraphBuilder& b, const std::string& x, int64_t scale, const std::string& name) {
  // Resize-11: roi unused for asymmetric; nearest + floor = torch's upsample_nearest2d.
  const auto roi = b.floats32(name + ".roi", {});
  const auto sc = b.floats32(name + ".scales", {1.f, 1.f, float(scale), float(scale)});
  return b.node("Resize", {x, roi, sc}, name,
                {Attr::str("mode", "nearest"), Attr::str("coordinate_transformation_mode", "asymmetric"),
                 Attr::str("nearest_mode", "floor")});
}

// The decoded head: [B, A, no], exactly ModelOutput::decoded.
std::string detect_head(GraphBuilder& b, const std::vector<std::string>& xs, const model::YoloImpl& net,
                        const std::vector<std::pair<int64_t, int64_t>>& hw, const std::string& name) {
  auto det = net.detect();
  OD_CHECK(det->fused(), "export: the detection head is not fused");
  const model::AnchorLayout& layout = net.layout();
  const int64_t na = det->na(), no = det->no();
  OD_CHECK(no == layout.no(), "export: the head has ", no, " rows per anchor, the layout ", layout.no());
  std::vector<std::string> flat;
  std::vector<torch::Tensor> mul_xy, add_xy, mul_wh;
  for (int64_t i = 0; i < det->nl(); ++i) {
    const std::string li = name + ".m." + std::to_string(i);
    auto y = conv2d(b, xs[i], *det->m[i]->as<nn::Conv2dImpl>(), li);
    const auto [ny, nx] = hw[i];
    // [B, na·no, ny, nx] → [B, na, no, ny·nx] → [B, na, ny·nx, no] → [B, na·ny·nx, no]
    y = b.node("Reshape", {y, b.ints(li + ".shape1", {0, na, no, ny * nx})}, li + ".view");
    y = b.node("Transpose", {y}, li + ".permute", {Attr::list("perm", {0, 1, 3, 2})});
    y = b.node("Reshape", {y, b.ints(li + ".shape2", {0, na * ny * nx, no})}, li + ".flat");
    flat.push_back(y);
    // Per-row constants: xy = σ·2s + (grid − 0.5)·s, wh = σ²·4·anchor.
    const double s = det->options.strides()[i];
    auto yv = torch::arange(ny, torch::kFloat).view({ny, 1}).expand({ny, nx});
    auto xv = torch::arange(nx, torch::kFloat).view({1, nx}).expand({ny, nx});
    auto grid = torch::stack({xv, yv}, 2).view({1, ny * nx, 2}).expand({na, ny * nx, 2});
    add_xy.push_back(((grid - 0.5) * s).reshape({-1, 2}));
    mul_xy.push_back(torch::full({na * ny * nx, 2}, 2.0 * s));
    auto anc = det->anchor_grid[i].reshape({na, 1, 2}).to(torch::kFloat).expand({na, ny * nx, 2});
    mul_wh.push_back((anc * 4.0).reshape({-1, 2}));
  }
  auto raw = b.node("Concat", flat, name + ".cat", {Attr::i64("axis", 1)});
  auto sg = b.node("Sigmoid", {raw}, name + ".sigmoid");
  auto slice = [&](int64_t start, int64_t end, const std::string& n) {
    return b.node("Slice", {sg, b.ints(n + ".starts", {start}), b.ints(n + ".ends", {end}), b.ints(n + ".axes", {2})},
                  n);
  };
  auto xy = slice(0, 2, name + ".xy");
  xy = b.node("Mul", {xy, b.weight(name + ".xy_scale", torch::cat(mul_xy).unsqueeze(0))}, name + ".xy_mul");
  xy = b.node("Add", {xy, b.weight(name + ".xy_offset", torch::cat(add_xy).unsqueeze(0))}, name + ".xy_px");
  auto wh = slice(2, 4, name + ".wh");
  wh = b.node("Mul", {wh, wh}, name + ".wh_sq");
  wh = b.node("Mul", {wh, b.weight(name + ".wh_scale", torch::cat(mul_wh).unsqueeze(0))}, name + ".wh_px");
  using L = model::AnchorLayout;
  using model::Extra;
  std::vector<std::string> parts{xy, wh, slice(L::kObj, layout.cls_end(), name + ".obj_cls")};
  const auto& o = net.options().distance_head();
  if (layout.has(Extra::kDistance)) {
    const int64_t c = layout.channel(Extra::kDistance);
    auto d = slice(c, c + 1, name + ".dist_sigmoid");
    if (o.norm() == model::DistanceNorm::kLog) {  // d = exp(y·log(d_max + 1)) − 1
      d = b.node("Mul", {d, b.scalar(name + ".log_dmax1", std::log(o.d_max() + 1.0))}, name + ".dist_log");
      d = b.node("Exp", {d}, name + ".dist_exp");
      d = b.node("Sub", {d, b.scalar(name + ".one", 1.0)}, name + ".dist_m");
    } else {  // d = y·d_max
      d = b.node("Mul", {d, b.scalar(name + ".d_max", o.d_max())}, name + ".dist_m");
    }
    parts.push_back(d);  // y ∈ [0, 1] keeps d in [0, d_max]: the native clamp is a no-op
  }
  if (layout.has(Extra::kDistanceScale)) {  // b = exp(min + (max − min)·σ), as YoloImpl::forward
    const int64_t c = layout.channel(Extra::kDistanceScale);
    auto s = slice(c, c + 1, name + ".scale_sigmoid");
    s = b.node("Mul", {s, b.scalar(name + ".scale_span", model::kLogScaleMax - model::kLogScaleMin)}, name + ".scale_mul");
    s = b.node("Add", {s, b.scalar(name + ".scale_min", model::kLogScaleMin)}, name + ".log_scale");
    parts.push_back(b.node("Exp", {s}, name + ".scale_b"));
  }
  return b.node("Concat", parts, name + ".decoded", {Attr::i64("axis", 2)});
}

std::string height_head(GraphBuilder& b, const std::string& feat, const model::YoloImpl& net) {
  const auto& hh = net.height_head;
  auto l0 = hh->ptr<nn::LinearImpl>(0);
  auto l2 = hh->ptr<nn::LinearImpl>(2);
  auto p = b.node("GlobalAveragePool", {feat}, "height_head.pool");
  p = b.node("Flatten", {p}, "height_head.flatten", {Attr::i64("axis", 1)});
  auto h = b.node("Gemm", {p, b.weight("height_head.0.weight", l0->weight), b.weight("height_head.0.bias", l0->bias)},
                  "height_head.0", {Attr::i64("transB", 1)});
  h = activation(b, h, Activation::silu(), "height_head.1");
  h = b.node("Gemm", {h, b.weight("height_head.2.weight", l2->weight), b.weight("height_head.2.bias", l2->bias)},
             "height_head.2", {Attr::i64("transB", 1)});
  h = b.node("Sigmoid", {h}, "height_head.sigmoid");
  return b.node("Mul", {h, b.scalar("height_head.h_max", net.options().height_head().h_max())}, "height_head.metres");
}

void add_value(google::protobuf::RepeatedPtrField<onnx::ValueInfoProto>* list, const std::string& name,
               onnx::TensorProto_DataType type, const std::vector<int64_t>& dims, bool dynamic_batch) {
  auto* v = list->Add();
  v->set_name(name);
  auto* tt = v->mutable_type()->mutable_tensor_type();
  tt->set_elem_type(type);
  auto* sh = tt->mutable_shape();
  for (size_t i = 0; i < dims.size(); ++i) {
    auto* d = sh->add_dim();
    if (dims[i] < 0)
      d->set_dim_param(i == 0 && dynamic_batch ? "batch" : "n" + std::to_string(i));
    else
      d->set_dim_value(dims[i]);
  }
}

template <class T>
std::string join(const std::vector<T>& v) {
  std::ostringstream os;
  for (size_t i = 0; i < v.size(); ++i) os << (i ? "," : "") << v[i];
  return os.str();
}

// Fails on options or a model this exporter cannot turn into a correct graph.
void check_export_options(const model::YoloImpl& net, const OnnxExportOptions& o) {
  const int64_t smax = net.strides().back();
  if (o.imgsz_h <= 0 || o.imgsz_w <= 0 || o.imgsz_h % smax || o.imgsz_w % smax)
    throw Error("export: image size " + std::to_string(o.imgsz_h) + "x" + std::to_string(o.imgsz_w) +
                " must be a positive multiple of " + std::to_string(smax));
  if (o.opset < 12) throw Error("export: opset " + std::to_string(o.opset) + " < 12 (GatherND-12 and Resize-11 are used)");
  if (!o.int8_input_scales.empty() && o.opset < 13)
    throw Error("export: int8 needs opset >= 13 (per-channel DequantizeLinear), got " + std::to_string(o.opset));
  if (!o.int8_input_scales.empty() && o.fp16) throw Error("export: int8 and fp16 exclude each other");
  // The hybrid head's distance is the learned correction times a lens-table
  // prior of the decoded box (model/geo_prior.hpp), which this graph does not
  // build: exporting the bare logit would give wrong distances silently.
  if (!net.geo_prior.is_empty())
    throw Error("export: model.distance_head 'geometric_prior' (Y7-D-Geo) cannot be exported to ONNX yet (the prior "
                "is not in the graph); use --format ckpt, or a model with distance_head 'learned'");
}

// Every int8 scale names a convolution the graph has: a calibration of
// another model fails here (the exporter also checks the reverse, with
// model::apply_int8, before it gets here).
void check_int8_sites(model::YoloImpl& net, const std::map<std::string, float>& scales) {
  std::set<std::string> names;
  for (const auto& s : model::int8_sites(net, 0)) names.insert(s.name);
  for (const auto& [name, scale] : scales)
    if (!names.count(name)) throw Error("export: the int8 calibration names " + name + ", which this model lacks");
}

// A fused float32 copy on the CPU; the caller's model stays as it is.
std::shared_ptr<model::YoloImpl> fused_float_copy(const model::YoloImpl& net_in) {
  auto net = std::dynamic_pointer_cast<model::YoloImpl>(net_in.clone(torch::kCPU));
  net->to(torch::kFloat);
  net->eval();
  net->fuse();
  return net;
}

void set_model_header(onnx::ModelProto& mp, int64_t opset_version) {
  mp.set_ir_version(onnx::IR_VERSION);  // 8 for ONNX 1.12
  mp.set_producer_name("omnidist");
  mp.set_producer_version(kVersion);
  mp.set_model_version(1);
  auto* opset = mp.add_opset_import();
  opset->set_domain("");
  opset->set_version(opset_version);
}

// The values the layers emitted so far: each layer's output and its spatial
// size, which the detection head's grid constants depend on.
struct LayerOutputs {
  std::string input;  ///< the network input, after the fp16 cast
  std::pair<int64_t, int64_t> input_hw;
  std::vector<std::string> out;
  std::vector<std::pair<int64_t, int64_t>> hw;
  std::string decoded;  ///< the detection head's output
  int64_t rows = 0;     ///< decoded rows (A)
  std::string in(int j) const { return j < 0 ? input : out[j]; }
  std::pair<int64_t, int64_t> in_hw(int j) const { return j < 0 ? input_hw : hw[j]; }
};

// A Sequential of Conv / RepConv repeats ('number' > 1 in the YAML).
std::string emit_repeated(GraphBuilder& b, const std::string& x, nn::Module& mod, const LayerInfo& L, size_t i,
                          const std::string& name, int64_t& h, int64_t& w) {
  std::string cur = x;
  int j = 0;
  for (const auto& c : mod.children()) {
    const std::string cn = name + "." + std::to_string(j++);
    int64_t s = 1;
    if (auto* cv = c->as<model::ConvImpl>()) {
      cur = conv_block(b, cur, *cv, cn);
      s = cv->options.s();
    } else if (auto* rc = c->as<model::RepConvImpl>()) {
      cur = repconv(b, cur, *rc, cn);
      s = rc->options.s();
    } else {
      throw Error("export: unsupported module in repeated layer " + std::to_string(i) + " (" + L.module + ")");
    }
    h = (h + s - 1) / s, w = (w + s - 1) / s;
  }
  return cur;
}

std::string emit_detect(GraphBuilder& b, const model::YoloImpl& net, const LayerInfo& L, const std::string& name,
                        LayerOutputs& g) {
  std::vector<std::string> xs;
  std::vector<std::pair<int64_t, int64_t>> lhw;
  for (int j : L.from) xs.push_back(g.in(j)), lhw.push_back(g.in_hw(j));
  for (const auto& [lh, lw] : lhw) g.rows += net.na() * lh * lw;
  g.decoded = detect_head(b, xs, net, lhw, name);
  return g.decoded;
}

// Layer i's nodes; returns its output and updates h, w (its input's spatial
// size on entry) to the output's.
std::string emit_layer(GraphBuilder& b, model::YoloImpl& net, size_t i, LayerOutputs& g, int64_t& h, int64_t& w) {
  const LayerInfo& L = net.layers()[i];
  const std::string name = "model." + std::to_string(i);
  nn::Module* mod = net.model->ptr(i).get();
  const std::string x = g.in(L.from[0]);
  switch (L.kind) {
    case LayerInfo::kConv: {
      auto* c = mod->as<model::ConvImpl>();
      auto y = conv_block(b, x, *c, name);
      const int64_t s = c->options.s();
      h = (h + s - 1) / s, w = (w + s - 1) / s;  // "same" padding: ceil(h / s)
      return y;
    }
    case LayerInfo::kRepConv: {
      auto* r = mod->as<model::RepConvImpl>();
      auto y = repconv(b, x, *r, name);
      const int64_t s = r->options.s();
      h = (h + s - 1) / s, w = (w + s - 1) / s;
      return y;
    }
    case LayerInfo::kSequential: return emit_repeated(b, x, *mod, L, i, name, h, w);
    case LayerInfo::kSPPCSPC: return sppcspc(b, x, *mod->as<model::SPPCSPCImpl>(), name);
    case LayerInfo::kMP: {
      const int64_t k = mod->as<model::MPImpl>()->k();
      auto y = maxpool(b, x, k, k, 0, name);
      h /= k, w /= k;
      return y;
    }
    case LayerInfo::kSP: {
      auto* sp = mod->as<model::SPImpl>();
      auto y = maxpool(b, x, sp->k(), sp->s(), sp->k() / 2, name);
      h = (h + 2 * (sp->k() / 2) - sp->k()) / sp->s() + 1, w = (w + 2 * (sp->k() / 2) - sp->k()) / sp->s() + 1;
      return y;
    }
    case LayerInfo::kUpsample: {
      const int64_t s = mod->as<model::UpsampleImpl>()->scale();
      auto y = upsample(b, x, s, name);
      h *= s, w *= s;
      return y;
    }
    case LayerInfo::kConcat: {
      std::vector<std::string> xs;
      for (int j : L.from) xs.push_back(g.in(j));
      return b.node("Concat", xs, name, {Attr::i64("axis", mod->as<model::ConcatImpl>()->dim())});
    }
    case LayerInfo::kDetect: return emit_detect(b, net, L, name, g);
    default: throw Error("export: unsupported module '" + L.module + "' in layer " + std::to_string(i));
  }
}

LayerOutputs emit_layers(GraphBuilder& b, model::YoloImpl& net, const OnnxExportOptions& o, const std::string& input) {
  const size_t n = net.layers().size();
  LayerOutputs g{input, {o.imgsz_h, o.imgsz_w}, std::vector<std::string>(n),
                 std::vector<std::pair<int64_t, int64_t>>(n), "", 0};
  for (size_t i = 0; i < n; ++i) {
    auto [h, w] = g.in_hw(net.layers()[i].from[0]);
    g.out[i] = emit_layer(b, net, i, g, h, w);
    g.hw[i] = {h, w};
  }
  OD_CHECK(!g.decoded.empty(), "export: the model has no detection head");
  return g;
}

// Graph outputs are float32 whatever the compute type.
std::string to_f32(GraphBuilder& b, bool fp16, const std::string& x, const std::string& name) {
  return fp16 ? b.node("Cast", {x}, name, {Attr::i64("to", onnx::TensorProto_DataType_FLOAT)})
              : b.node("Identity", {x}, name);
}

// detections [B, A, no] and, with a height head, camera_height [B, 1].
void add_outputs(GraphBuilder& b, onnx::GraphProto* g, const model::YoloImpl& net, const OnnxExportOptions& o,
                 const LayerOutputs& layers, int64_t B) {
  const int64_t no = net.no();
  to_f32(b, o.fp16, layers.decoded, "detections");
  add_value(g->mutable_output(), "detections", onnx::TensorProto_DataType_FLOAT, {B, layers.rows, no}, o.dynamic_batch);
  if (!net.height_head.is_empty()) {
    to_f32(b, o.fp16, height_head(b, layers.out[net.spec().backbone_size - 1], net), "camera_height");
    add_value(g->mutable_output(), "camera_height", onnx::TensorProto_DataType_FLOAT, {B, 1}, o.dynamic_batch);
  }
}

// NonMaxSuppression wants boxes [B, A, 4] (centre form here) and scores
// [B, C, A]; the score is obj·cls as in eval::non_max_suppression (obj
// alone for nc = 1). Runs in float32 whatever the weights.
void add_nms(GraphBuilder& b, onnx::GraphProto* g, const OnnxExportOptions& o, const model::AnchorLayout& layout) {
  using L = model::AnchorLayout;
  const int64_t no = layout.no();
  auto boxes = b.node("Slice", {"detections", b.ints("nms.b0", {L::kBox}), b.ints("nms.b1", {L::kBox + 4}), b.ints("nms.ax", {2})}, "nms.boxes");
  auto obj = b.node("Slice", {"detections", b.ints("nms.o0", {L::kObj}), b.ints("nms.o1", {L::kObj + 1}), b.ints("nms.ax2", {2})}, "nms.obj");
  std::string score = obj;
  if (layout.nc() > 1) {
    auto cls = b.node("Slice", {"detections", b.ints("nms.c0", {L::kCls}), b.ints("nms.c1", {layout.cls_end()}), b.ints("nms.ax3", {2})}, "nms.cls");
    score = b.node("Mul", {obj, cls}, "nms.score");
  }
  score = b.node("Transpose", {score}, "nms.scores", {Attr::list("perm", {0, 2, 1})});
  auto sel = b.node("NonMaxSuppression",
                    {boxes, score, b.ints("nms.max_det", {o.nms_max_det}), b.floats32("nms.iou", {float(o.nms_iou)}),
                     b.floats32("nms.conf", {float(o.nms_conf)})},
                    "nms", {Attr::i64("center_point_box", 1)}, "nms_indices");
  // Rows of `detections` picked by (batch, row) = columns 0 and 2.
  auto br = b.node("Gather", {sel, b.ints("nms.cols", {0, 2})}, "nms.batch_row", {Attr::i64("axis", 1)});
  b.node("GatherND", {"detections", br}, "nms_detections");
  add_value(g->mutable_output(), "nms_indices", onnx::TensorProto_DataType_INT64, {-1, 3}, false);
  add_value(g->mutable_output(), "nms_detections", onnx::TensorProto_DataType_FLOAT, {-1, no}, false);
}

// What a deployment needs to interpret the outputs.
void add_metadata(onnx::ModelProto& mp, const model::YoloImpl& net, const OnnxExportOptions& o) {
  std::map<std::string, std::string> meta = o.metadata;
  const auto& mo = net.options();
  const int64_t nc = net.nc();
  meta["format"] = "omnidist-onnx-v1";
  meta["model_cfg"] = mo.cfg();
  meta["nc"] = std::to_string(nc);
  meta["na"] = std::to_string(net.na());
  meta["num_extras"] = std::to_string(net.num_extras());
  meta["strides"] = join(net.strides());
  {
    auto a = net.anchors().reshape({-1});
    std::ostringstream os;
    for (int64_t k = 0; k < a.numel(); ++k) os << (k ? "," : "") << a[k].item<double>();
    meta["anchors"] = os.str();
  }
  meta["imgsz"] = std::to_string(o.imgsz_h) + "," + std::to_string(o.imgsz_w);
  meta["distance"] = net.num_extras() > 0 ? "true" : "false";
  meta["d_max"] = std::to_string(mo.distance_head().d_max());
  meta["dist_norm"] = model::to_string(mo.distance_head().norm());
  meta["camera_height"] = net.height_head.is_empty() ? "false" : "true";
  meta["h_max"] = std::to_string(mo.height_head().h_max());
  meta["precision"] = o.fp16 ? "fp16" : !o.int8_input_scales.empty() ? "int8" : "fp32";
  meta["with_nms"] = o.with_nms ? "true" : "false";
  meta["input"] = "images: [B,3,H,W] float32 RGB /255, letterboxed (pad 114)";
  meta["output_layout"] = "detections: [B,A," + std::to_string(net.no()) + "] " + net.layout().describe();
  meta["extras"] = join(net.layout().extra_names());
  meta["distance_uncertainty"] = model::to_string(mo.distance_head().uncertainty());
  for (const auto& [k, v] : meta) {
    auto* p = mp.add_metadata_props();
    p->set_key(k);
    p->set_value(v);
  }
}

}  // namespace

std::string export_onnx(const model::YoloImpl& net_in, const OnnxExportOptions& o) {
  check_export_options(net_in, o);
  const auto net = fused_float_copy(net_in);

  onnx::ModelProto mp;
  set_model_header(mp, o.opset);
  auto* g = mp.mutable_graph();
  g->set_name("omnidist_yolov7");
  GraphBuilder b(g, o.fp16);
  if (!o.int8_input_scales.empty()) {
    check_int8_sites(*net, o.int8_input_scales);
    b.set_int8_scales(&o.int8_input_scales);
  }

  const int64_t B = o.dynamic_batch ? -1 : 1;
  add_value(g->mutable_input(), "images", onnx::TensorProto_DataType_FLOAT, {B, 3, o.imgsz_h, o.imgsz_w},
            o.dynamic_batch);
  std::string input = "images";
  if (o.fp16) input = b.node("Cast", {input}, "images_fp16", {Attr::i64("to", onnx::TensorProto_DataType_FLOAT16)});

  const LayerOutputs layers = emit_layers(b, *net, o, input);
  add_outputs(b, g, *net, o, layers, B);
  if (o.with_nms) add_nms(b, g, o, net->layout());
  add_metadata(mp, *net, o);
  std::string bytes;
  OD_CHECK(mp.SerializeToString(&bytes), "export: protobuf serialisation failed");
  return bytes;
}

void write_onnx(const std::string& path, const model::YoloImpl& net, const OnnxExportOptions& o) {
  const std::string bytes = export_onnx(net, o);
  check_onnx(bytes);
  write_file_atomic(path, bytes);
}

}  // namespace omnidist::exporter
