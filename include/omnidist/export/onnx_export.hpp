#pragma once
// ONNX export of a YOLOv7(+distance) model, written with Debian's libonnx
// (ONNX 1.12 protobuf classes): the fused graph, the decode and metadata.
//
//   exporter::OnnxExportOptions o;
//   o.imgsz = 640;
//   exporter::write_onnx("model.onnx", *net, o);   // net: a trained Yolo
//   auto rep = exporter::check_onnx_file("model.onnx");  // checker + shapes
//
// Graph: input `images` [B, 3, H, W] float32 RGB in [0, 1] (letterboxed);
// output `detections` [B, A, 5 + nc + E]: cx cy w h (input pixels), obj,
// cls_0.. (sigmoid), distance (metres), as ModelOutput::decoded; output
// `camera_height` [B, 1] (metres) when the model has that head; with NMS
// also `nms_indices` [K, 3] (batch, class, row) and `nms_detections` [K, no].
// The ONNX headers stay out of this header (protobuf is heavy).
#include <torch/torch.h>

#include <map>
#include <string>
#include <vector>

namespace omnidist::model {
class YoloImpl;
}

namespace omnidist::exporter {

struct OnnxExportOptions {
  int imgsz_h = 640, imgsz_w = 640;  ///< fixed spatial size (grids and anchors are constants)
  bool fp16 = false;                 ///< fp16 weights and compute; inputs/outputs stay float32 (Cast nodes)
  bool dynamic_batch = false;        ///< batch dimension symbolic ("batch"), else 1
  bool with_nms = false;             ///< append ONNX NonMaxSuppression
  double nms_iou = 0.45, nms_conf = 0.25;
  int nms_max_det = 300;             ///< max_output_boxes_per_class
  int opset = 12;                    ///< 13 at least with int8 (per-channel DequantizeLinear)
  /// int8 QDQ graph: each int8 convolution's input scale by module name
  /// (model/quantization.hpp Int8Calibration::input_scales); empty: float.
  std::map<std::string, float> int8_input_scales;
  /// Extra metadata_props (class names, calibration, ...) next to the ones
  /// the exporter writes itself (nc, strides, anchors, d_max, dist_norm, ...).
  std::map<std::string, std::string> metadata;
};

/// The serialized ModelProto. Exports a fused copy; `net` is not changed.
/// Throws omnidist::Error on a module the exporter does not know.
std::string export_onnx(const model::YoloImpl& net, const OnnxExportOptions& o);
/// export_onnx + check_onnx + write_file_atomic.
void write_onnx(const std::string& path, const model::YoloImpl& net, const OnnxExportOptions& o);

struct OnnxCheckReport {
  int64_t ir_version = 0, opset = 0;
  std::vector<std::string> inputs, outputs;
  /// Every value's shape after onnx::shape_inference, -1 for a symbolic dim.
  std::map<std::string, std::vector<int64_t>> shapes;
  std::map<std::string, std::string> metadata;
  std::vector<std::string> op_types;  ///< distinct, sorted
  std::map<std::string, int> op_counts;  ///< nodes per op type
};

/// onnx::checker::check_model + strict shape inference; omnidist::Error with
/// the checker's message when either fails.
OnnxCheckReport check_onnx(const std::string& model_bytes);
/// The graph's initializers of type float, int8 and int64 by name, as CPU
/// tensors (float, char, long): what a file stores, read back for checks.
std::map<std::string, torch::Tensor> onnx_initializers(const std::string& model_bytes);
OnnxCheckReport check_onnx_file(const std::string& path);

}  // namespace omnidist::exporter
