#include "omnidist/export/onnx_runner.hpp"

#include <onnx/onnx_pb.h>

#include <opencv2/dnn.hpp>
#include <sstream>

#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"

namespace omnidist::exporter {

std::map<std::string, std::string> read_onnx_metadata(const std::string& path) {
  const auto b = model::read_bytes(path);
  onnx::ModelProto mp;
  if (!mp.ParseFromArray(b.data(), int(b.size()))) throw InputError(path, 0, "not an ONNX model");
  std::map<std::string, std::string> m;
  for (const auto& p : mp.metadata_props()) m[p.key()] = p.value();
  return m;
}

struct OnnxRunner::Impl {
  cv::dnn::Net net;
  std::vector<std::string> outputs;
};

OnnxRunner::OnnxRunner(const std::string& path) : impl_(std::make_unique<Impl>()) {
  meta_ = read_onnx_metadata(path);
  auto need = [&](const char* k) -> const std::string& {
    auto it = meta_.find(k);
    if (it == meta_.end()) throw InputError(path, 0, std::string("ONNX file lacks metadata '") + k + "' (not exported by omnidist?)");
    return it->second;
  };
  if (need("format") != "omnidist-onnx-v1") throw InputError(path, 0, "unknown ONNX metadata format '" + need("format") + "'");
  if (need("with_nms") == "true")
    throw InputError(path, 0, "exported --with-nms: OpenCV 4.6 DNN has no NonMaxSuppression; export without it for detect");
  nc_ = std::stoi(need("nc"));
  const std::string sz = need("imgsz");
  h_ = std::stoi(sz.substr(0, sz.find(',')));
  w_ = std::stoi(sz.substr(sz.find(',') + 1));
  const std::string st = need("strides");
  stride_ = std::stoi(st.substr(st.rfind(',') + 1));
  d_max_ = std::stod(need("d_max"));
  distance_ = need("distance") == "true";
  {
    const auto ex = meta_.find("num_extras");
    const int64_t extras = ex != meta_.end() ? std::stoll(ex->second) : (distance_ ? 1 : 0);
    try {
      layout_ = model::AnchorLayout::from_columns(model::AnchorLayout::kCls + nc_ + extras, nc_);
    } catch (const Error& e) {
      throw InputError(path, 0, std::string("metadata: ") + e.what());
    }
  }
  height_ = need("camera_height") == "true";
  // OpenCV DNN runs float32 graphs only ("Unsupported data type: FLOAT16").
  const auto prec = meta_.find("precision");
  if (prec != meta_.end() && prec->second == "fp16")
    throw InputError(path, 0,
                     "an fp16 ONNX file: OpenCV DNN, which detect runs ONNX files with, takes float32 graphs only; "
                     "export one for detect with `omnidist export --weights CKPT --format onnx --precision fp32` "
                     "(or detect with the .ckpt itself); keep the fp16 file for ONNX Runtime or TensorRT on a GPU");
  // OpenCV 4.6 reads no per-channel DequantizeLinear of an initializer.
  if (prec != meta_.end() && prec->second == "int8")
    throw InputError(path, 0,
                     "an int8 (QDQ) ONNX file: OpenCV DNN, which detect runs ONNX files with, cannot read its "
                     "per-channel DequantizeLinear; detect with the .ckpt and --precision int8 (the same int8 "
                     "scales, on oneDNN), and keep the file for TensorRT or ONNX Runtime");
  try {
    impl_->net = cv::dnn::readNetFromONNX(path);
  } catch (const cv::Exception& e) {
    throw InputError(path, 0, std::string("OpenCV DNN cannot read it: ") + e.what());
  }
  impl_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  impl_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  impl_->outputs = {"detections"};
  if (height_) impl_->outputs.push_back("camera_height");
}

OnnxRunner::~OnnxRunner() = default;

OnnxRunner::Output OnnxRunner::forward(const torch::Tensor& images) {
  auto x = images.to(torch::kCPU, torch::kFloat).contiguous();
  OD_CHECK(x.dim() == 4 && x.size(1) == 3 && x.size(2) == h_ && x.size(3) == w_, "OnnxRunner: expected [B, 3, ", h_,
           ", ", w_, "], got ", x.sizes());
  const int dims[4] = {int(x.size(0)), 3, h_, w_};
  cv::Mat blob(4, dims, CV_32F, x.data_ptr<float>());
  impl_->net.setInput(blob, "images");
  std::vector<cv::Mat> outs;
  impl_->net.forward(outs, impl_->outputs);
  auto to_tensor = [](const cv::Mat& m) {
    std::vector<int64_t> shape(m.size.p, m.size.p + m.dims);
    OD_CHECK(m.isContinuous() && m.type() == CV_32F, "OnnxRunner: unexpected output Mat");
    return torch::from_blob(const_cast<uchar*>(m.data), shape, torch::kFloat).clone();
  };
  Output o;
  o.decoded = to_tensor(outs[0]);
  if (o.decoded.dim() == 2) o.decoded = o.decoded.unsqueeze(0);
  if (height_) o.height_m = to_tensor(outs[1]).reshape({-1});
  return o;
}

std::vector<std::string> OnnxRunner::names() const {
  std::vector<std::string> n;
  auto it = meta_.find("names");
  if (it != meta_.end()) {
    std::istringstream is(it->second);
    for (std::string line; std::getline(is, line);) n.push_back(line);
  }
  if (int(n.size()) != nc_) {
    n.clear();
    for (int c = 0; c < nc_; ++c) n.push_back(std::to_string(c));
  }
  return n;
}

}  // namespace omnidist::exporter
