#pragma once
// Runs an exported model with OpenCV's DNN module (cv::dnn::readNetFromONNX)
// and reads its metadata, so `omnidist detect --weights model.onnx` works
// without LibTorch's model code.
//
//   exporter::OnnxRunner r("model.onnx");
//   auto out = r.forward(images);  // images: [B, 3, H, W] float32 in [0, 1]
//   out.decoded;                   // [B, A, 5 + nc + E], as ModelOutput::decoded
#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "omnidist/model/anchor_layout.hpp"

namespace omnidist::exporter {

/// metadata_props of an ONNX file (key → value); InputError if unreadable.
std::map<std::string, std::string> read_onnx_metadata(const std::string& path);

class OnnxRunner {
 public:
  explicit OnnxRunner(const std::string& path);
  ~OnnxRunner();
  struct Output {
    torch::Tensor decoded;  ///< [B, A, no]
    torch::Tensor height_m; ///< [B] metres; undefined without the head
  };
  Output forward(const torch::Tensor& images);
  const std::map<std::string, std::string>& metadata() const { return meta_; }
  int nc() const { return nc_; }
  /// The rows of `decoded`, from the metadata (`extras`, or `num_extras`).
  const model::AnchorLayout& layout() const { return layout_; }
  int imgsz_h() const { return h_; }
  int imgsz_w() const { return w_; }
  int max_stride() const { return stride_; }
  double d_max() const { return d_max_; }
  bool has_distance() const { return distance_; }
  /// Class names from the metadata (`names`, one per line); "0", "1", ... if absent.
  std::vector<std::string> names() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::map<std::string, std::string> meta_;
  model::AnchorLayout layout_;
  int nc_ = 0, h_ = 0, w_ = 0, stride_ = 32;
  double d_max_ = 0;
  bool distance_ = false, height_ = false;
};

}  // namespace omnidist::exporter
