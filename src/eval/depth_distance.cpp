#include "omnidist/eval/depth_distance.hpp"

#include <torch/script.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/model/depth_anything.hpp"
#include "omnidist/model/device_precision.hpp"

namespace omnidist::eval {

namespace {

std::string shape_str(c10::IntArrayRef s) {
  std::ostringstream os;
  os << "[";
  for (size_t i = 0; i < s.size(); ++i) os << (i ? ", " : "") << s[i];
  return os.str() + "]";
}

template <typename T>
T get(const YAML::Node& n, const std::string& key) {
  try {
    return n[key].as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError("eval.depth_model." + key, "has the wrong type (value: " + YAML::Dump(n[key]) + ")");
  }
}

void triple(const YAML::Node& n, const std::string& key, double* out) {
  auto v = get<std::vector<double>>(n, key);
  if (v.size() != 3) throw ConfigError("eval.depth_model." + key, "needs 3 values (R, G, B)");
  std::copy(v.begin(), v.end(), out);
}

}  // namespace

DepthModelOptions DepthModelOptions::from_yaml(const YAML::Node& node) {
  DepthModelOptions o;
  if (!node || node.IsNull() || (node.IsMap() && node.size() == 0))
    throw ConfigError("eval.depth_model", "missing: give arch + weights (native Depth-Anything-V2) or path (TorchScript)");
  if (!node.IsMap()) throw ConfigError("eval.depth_model", "must be a map of options");
  for (const auto& kv : node) {
    const auto key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    if (key == "path") o.path = get<std::string>(node, key);
    else if (key == "arch") o.arch = get<std::string>(node, key);
    else if (key == "weights") o.weights = get<std::string>(node, key);
    else if (key == "max_depth") {
      o.max_depth = get<double>(node, key);
      if (!(o.max_depth > 0)) throw ConfigError("eval.depth_model.max_depth", "must be > 0");
    } else if (key == "input_size" && v.IsScalar()) {
      o.input_size = get<int>(node, key);
      if (o.input_size < 14) throw ConfigError("eval.depth_model.input_size", "must be >= 14 (one patch)");
      o.input_w = o.input_h = -1;  // a scalar is the native model's; checked below
    } else if (key == "input_size") {
      auto s = get<std::vector<int>>(node, key);
      if (s.size() != 2 || s[0] <= 0 || s[1] <= 0)
        throw ConfigError("eval.depth_model.input_size", "needs [width, height], both > 0");
      o.input_w = s[0], o.input_h = s[1];
    } else if (key == "mean") triple(node, key, o.mean);
    else if (key == "std") {
      triple(node, key, o.stdev);
      for (double s : o.stdev)
        if (!(s > 0)) throw ConfigError("eval.depth_model.std", "values must be > 0");
    } else if (key == "output") {
      o.output = get<std::string>(node, key);
      if (o.output != "metric" && o.output != "disparity")
        throw ConfigError("eval.depth_model.output", "must be metric or disparity, not '" + o.output + "'");
    } else if (key == "n_lowest") {
      o.n_lowest = get<int>(node, key);
      if (o.n_lowest < 1) throw ConfigError("eval.depth_model.n_lowest", "must be >= 1");
    } else if (key == "fit_split") o.fit_split = get<std::string>(node, key);
    else if (key == "fit_images") o.fit_images = get<int>(node, key);
    else if (key == "scale") {
      if (!v.IsNull()) o.scale = get<double>(node, key);
    } else if (key == "shift") {
      if (!v.IsNull()) o.shift = get<double>(node, key);
    } else {
      throw ConfigError("eval.depth_model." + key,
                        "unknown option (arch, weights, max_depth, path, input_size, mean, std, output, n_lowest, "
                        "fit_split, fit_images, scale, shift)");
    }
  }
  if (o.path.empty() == o.arch.empty())
    throw ConfigError(o.path.empty() ? "eval.depth_model" : "eval.depth_model.path",
                      o.path.empty() ? "missing: give arch + weights (native Depth-Anything-V2) or path (TorchScript)"
                                     : "give either path (TorchScript) or arch (native), not both");
  if (o.native()) {
    model::DepthAnythingOptions::preset(o.arch, "eval.depth_model.arch");  // a known size
    if (o.weights.empty())
      throw ConfigError("eval.depth_model.weights", "missing: the native model needs the official state dict (.pth)");
    if (node["input_size"] && !node["input_size"].IsScalar())
      throw ConfigError("eval.depth_model.input_size", "the native model takes one number (the shorter side, e.g. 518)");
  } else {
    if (!o.weights.empty()) throw ConfigError("eval.depth_model.weights", "belongs to arch (native); a TorchScript path holds its weights");
    if (o.input_w < 0) throw ConfigError("eval.depth_model.input_size", "a TorchScript model needs [width, height]");
  }
  if (o.scale.has_value() != o.shift.has_value())
    throw ConfigError("eval.depth_model.scale", "give both scale and shift, or neither (then they are fitted)");
  return o;
}

std::pair<int, int> depth_anything_input_size(int width, int height, int input_size) {
  const double scale = std::max(static_cast<double>(input_size) / height, static_cast<double>(input_size) / width);
  auto side = [&](double x) {
    // np.round: half to even, which std::nearbyint does in the default rounding mode.
    int y = static_cast<int>(std::nearbyint(x / 14) * 14);
    if (y < input_size) y = static_cast<int>(std::ceil(x / 14) * 14);
    return y;
  };
  return {side(scale * width), side(scale * height)};
}

struct DepthModelDistance::Net {
  torch::jit::Module script;
  model::DepthAnything native{nullptr};
  torch::Device device{torch::kCPU};
  torch::Dtype dtype = torch::kFloat32;
};

DepthModelDistance::DepthModelDistance(DepthModelOptions opt, double d_max)
    : net_(std::make_unique<Net>()), opt_(std::move(opt)), d_max_(d_max) {
  if (opt_.native()) {
    auto mo = model::DepthAnythingOptions::preset(opt_.arch, "eval.depth_model.arch");
    mo.metric(opt_.output == "metric").max_depth(opt_.max_depth);
    net_->native = model::DepthAnything(mo);
    model::load_depth_anything_weights(*net_->native, opt_.weights);
    net_->native->eval();
    net_->device = model::device_from_string(opt_.device);
    const auto p = model::choose_precision(opt_.precision, net_->device, "depth model");
    if (p == model::Precision::kINT8) throw Error("depth model: precision int8 is for the detector; use fp32 or bf16");
    net_->dtype = model::to_dtype(p);
    net_->native->to(net_->device, net_->dtype);
    return;
  }
  try {
    net_->script = torch::jit::load(opt_.path);
  } catch (const c10::Error& e) {
    throw InputError(opt_.path, 0, std::string("cannot load the TorchScript depth model: ") + e.what_without_backtrace());
  }
  net_->script.eval();
}

DepthModelDistance::~DepthModelDistance() = default;

cv::Mat DepthModelDistance::predict_native(const cv::Mat& bgr) {
  cv::Mat rgb, unit, sized;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(unit, CV_64FC3, 1.0 / 255);  // the official code resizes and normalises in float64
  const auto [w, h] = depth_anything_input_size(bgr.cols, bgr.rows, opt_.input_size);
  cv::resize(unit, sized, {w, h}, 0, 0, cv::INTER_CUBIC);
  cv::Mat f(sized.size(), CV_32FC3);
  for (int r = 0; r < sized.rows; ++r) {
    const double* in = sized.ptr<double>(r);
    float* out = f.ptr<float>(r);
    for (int k = 0; k < 3 * sized.cols; ++k) out[k] = static_cast<float>((in[k] - opt_.mean[k % 3]) / opt_.stdev[k % 3]);
  }
  auto x = torch::from_blob(f.data, {1, f.rows, f.cols, 3}, torch::kFloat32).permute({0, 3, 1, 2});
  x = x.to(net_->device, net_->dtype).contiguous();
  torch::Tensor y;
  {
    c10::InferenceMode guard;
    y = net_->native->forward(x).to(torch::kFloat32).unsqueeze(1);
    namespace F = torch::nn::functional;
    y = F::interpolate(y, F::InterpolateFuncOptions()
                              .size(std::vector<int64_t>{bgr.rows, bgr.cols})
                              .mode(torch::kBilinear)
                              .align_corners(true));
    y = y.reshape({bgr.rows, bgr.cols}).to(torch::kCPU).contiguous();
  }
  return cv::Mat(bgr.rows, bgr.cols, CV_32F, y.data_ptr<float>()).clone();
}

cv::Mat DepthModelDistance::predict_map(const cv::Mat& bgr) {
  OD_CHECK(!bgr.empty() && bgr.type() == CV_8UC3, "depth model: expects a BGR uint8 image");
  if (opt_.native()) return predict_native(bgr);
  cv::Mat rgb, small;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (rgb.cols != opt_.input_w || rgb.rows != opt_.input_h)
    cv::resize(rgb, small, {opt_.input_w, opt_.input_h}, 0, 0, cv::INTER_CUBIC);
  else
    small = rgb;
  cv::Mat f;
  small.convertTo(f, CV_32FC3, 1.0 / 255);
  auto x = torch::from_blob(f.data, {1, f.rows, f.cols, 3}, torch::kFloat32).permute({0, 3, 1, 2}).clone();
  for (int c = 0; c < 3; ++c) x[0][c].sub_(opt_.mean[c]).div_(opt_.stdev[c]);

  torch::jit::IValue out;
  {
    c10::InferenceMode guard;
    out = net_->script.forward({x});
  }
  if (!out.isTensor())
    throw Error("depth model " + opt_.path + ": output for input " + shape_str(x.sizes()) + " is " +
                out.tagKind() + ", expected a tensor [1, 1, h, w], [1, h, w] or [h, w]");
  auto y = out.toTensor().to(torch::kCPU, torch::kFloat32);
  const auto s = y.sizes();
  const bool ok = (s.size() == 4 && s[0] == 1 && s[1] == 1) || (s.size() == 3 && s[0] == 1) || s.size() == 2;
  if (!ok || y.numel() == 0)
    throw Error("depth model " + opt_.path + ": output shape " + shape_str(s) + " for input " +
                shape_str(x.sizes()) + "; expected [1, 1, h, w], [1, h, w] or [h, w]");
  y = y.reshape({s[s.size() - 2], s[s.size() - 1]}).contiguous();
  cv::Mat m(static_cast<int>(y.size(0)), static_cast<int>(y.size(1)), CV_32F, y.data_ptr<float>());
  cv::Mat full;
  if (m.size() != bgr.size())
    cv::resize(m, full, bgr.size(), 0, 0, cv::INTER_LINEAR);
  else
    full = m.clone();
  return full;
}

double DepthModelDistance::box_statistic(const cv::Mat& map, float x1, float y1, float x2, float y2) const {
  // Pixels whose centre lies in the box (at least the pixel under the box centre).
  int c0 = std::max(0, static_cast<int>(std::ceil(x1 - 0.5f))), c1 = std::min(map.cols - 1, static_cast<int>(std::floor(x2 - 0.5f)));
  int r0 = std::max(0, static_cast<int>(std::ceil(y1 - 0.5f))), r1 = std::min(map.rows - 1, static_cast<int>(std::floor(y2 - 0.5f)));
  if (c0 > c1 || r0 > r1) {
    c0 = c1 = std::clamp(static_cast<int>(0.5f * (x1 + x2)), 0, map.cols - 1);
    r0 = r1 = std::clamp(static_cast<int>(0.5f * (y1 + y2)), 0, map.rows - 1);
  }
  std::vector<float> v;
  v.reserve(size_t(c1 - c0 + 1) * (r1 - r0 + 1));
  for (int r = r0; r <= r1; ++r) {
    const float* row = map.ptr<float>(r);
    for (int c = c0; c <= c1; ++c)
      if (std::isfinite(row[c])) v.push_back(row[c]);
  }
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t n = std::min<size_t>(v.size(), static_cast<size_t>(opt_.n_lowest));
  // Nearest points: lowest depths, or largest disparities.
  if (opt_.output == "metric")
    std::nth_element(v.begin(), v.begin() + (n - 1), v.end());
  else
    std::nth_element(v.begin(), v.begin() + (n - 1), v.end(), std::greater<float>());
  double s = 0;
  for (size_t i = 0; i < n; ++i) s += v[i];
  return s / n;
}

double DepthModelDistance::to_distance(double stat) const {
  const double cap = d_max_ > 0 ? d_max_ : std::numeric_limits<double>::infinity();
  if (!std::isfinite(stat)) return cap;
  double d = stat;
  if (opt_.output == "disparity") {
    OD_CHECK(fitted(), "depth model: disparity output needs scale/shift (fit() or eval.depth_model.scale/shift)");
    const double inv = *opt_.scale * stat + *opt_.shift;
    d = inv > 0 ? 1.0 / inv : cap;
  }
  return std::clamp(d, 0.0, cap);
}

void DepthModelDistance::estimate(const cv::Mat& image, cv::Size, std::vector<Detection>& dets) {
  if (dets.empty()) return;
  const cv::Mat map = predict_map(image);
  for (auto& d : dets) d.distance = static_cast<float>(to_distance(box_statistic(map, d.x1, d.y1, d.x2, d.y2)));
}

namespace {

// Running sums of the least-squares fit y = a·x + b (x = box disparity, y = 1/d).
struct FitSums {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
};

void accumulate_fit(DepthModelDistance& est, const cv::Mat& image, const std::vector<GroundTruth>& truths,
                           FitSums& f) {
  bool any = false;
  for (const auto& g : truths) any = any || g.distance > 0;
  if (!any) return;
  const cv::Mat map = est.predict_map(image);
  for (const auto& g : truths) {
    if (!(g.distance > 0)) continue;
    const double x = est.box_statistic(map, g.x1, g.y1, g.x2, g.y2);
    if (!std::isfinite(x)) continue;
    const double y = 1.0 / g.distance;
    f.sx += x, f.sy += y, f.sxx += x * x, f.sxy += x * y;
    ++f.n;
  }
}

std::pair<double, double> solve_fit(const FitSums& f) {
  const double det = f.n * f.sxx - f.sx * f.sx;
  if (f.n < 2 || !(std::fabs(det) > 1e-12 * std::max(1.0, f.n * f.sxx)))
    throw Error("depth model: cannot fit scale/shift: " + std::to_string(f.n) +
                " usable ground-truth boxes (known distance > 0, distinct disparities; at least 2 are needed)");
  const double a = (f.n * f.sxy - f.sx * f.sy) / det;
  return {a, (f.sy - a * f.sx) / f.n};
}

}  // namespace

int DepthModelDistance::fit(const std::vector<DepthFitSample>& samples) {
  FitSums f;
  for (const auto& s : samples) accumulate_fit(*this, s.image, s.truths, f);
  const auto [a, b] = solve_fit(f);
  opt_.scale = a;
  opt_.shift = b;
  return f.n;
}

int DepthModelDistance::fit(const data::Dataset& ds) {
  const size_t limit = opt_.fit_images > 0 ? std::min<size_t>(ds.size(), opt_.fit_images) : ds.size();
  data::Diagnostics diag;
  FitSums f;
  for (size_t i = 0; i < limit; ++i) {
    auto s = ds.load(i, &diag);
    if (!s) continue;
    std::vector<GroundTruth> truths;
    for (const auto& o : s->objects)
      truths.push_back({o.cls, o.box.x, o.box.y, o.box.x + o.box.width, o.box.y + o.box.height, o.distance});
    accumulate_fit(*this, s->image, truths, f);
  }
  const auto [a, b] = solve_fit(f);
  opt_.scale = a;
  opt_.shift = b;
  return f.n;
}

}  // namespace omnidist::eval
