#include "omnidist/model/quantization.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"

namespace omnidist::model {

float symmetric_scale(float clip) {
  if (!(clip > 0) || !std::isfinite(clip)) return 1.f;
  return clip / float(kInt8Max);
}

int8_t quantize_value(float x, float scale) {
  const float q = std::nearbyint(x / scale);  // the default rounding mode: half to even, as oneDNN and ONNX
  return static_cast<int8_t>(std::clamp(q, -128.f, 127.f));
}

std::vector<float> per_channel_scales(const float* w, int64_t rows, int64_t cols) {
  std::vector<float> s(rows);
  for (int64_t r = 0; r < rows; ++r) {
    float m = 0;
    for (int64_t c = 0; c < cols; ++c) m = std::max(m, std::fabs(w[r * cols + c]));
    s[r] = symmetric_scale(m);
  }
  return s;
}

ClipMethod parse_clip_method(const std::string& s) {
  if (s == "max") return ClipMethod::kMax;
  if (s == "percentile") return ClipMethod::kPercentile;
  if (s == "mse") return ClipMethod::kMse;
  throw ConfigError("quant.method", "unknown clip method '" + s + "' (max, percentile or mse)");
}

const char* clip_method_name(ClipMethod m) {
  switch (m) {
    case ClipMethod::kMax: return "max";
    case ClipMethod::kPercentile: return "percentile";
    case ClipMethod::kMse: return "mse";
  }
  return "?";
}

AbsHistogram::AbsHistogram(float m, int bins) : max_abs(m), counts(std::max(bins, 1), 0.0) {}

double AbsHistogram::total() const { return std::accumulate(counts.begin(), counts.end(), 0.0); }

void AbsHistogram::add(const float* v, int64_t n) {
  const double w = bin_width();
  const int last = int(counts.size()) - 1;
  for (int64_t i = 0; i < n; ++i) {
    const double a = std::fabs(v[i]);
    const int b = w > 0 ? std::min(last, int(a / w)) : 0;
    counts[b] += 1;
  }
}

void AbsHistogram::add_counts(const std::vector<double>& c) {
  OD_CHECK(c.size() == counts.size(), "AbsHistogram: ", c.size(), " counts for ", counts.size(), " bins");
  for (std::size_t i = 0; i < c.size(); ++i) counts[i] += c[i];
}

namespace {

// Σ count · error² of the bins' centres quantized with a grid clipped at `clip`.
double expected_sq_error(const AbsHistogram& h, double clip) {
  const double step = clip / kInt8Max, rounding = step * step / 12.0, w = h.bin_width();
  double e = 0;
  for (std::size_t i = 0; i < h.counts.size(); ++i) {
    if (h.counts[i] == 0) continue;
    const double x = (double(i) + 0.5) * w;
    // Below half a step a value rounds to 0 (error x); above the clip it saturates.
    const double err2 = x > clip ? (x - clip) * (x - clip) : std::min(x * x, rounding);
    e += h.counts[i] * err2;
  }
  return e;
}

}  // namespace

float choose_clip(const AbsHistogram& h, ClipMethod method, double percentile) {
  const double total = h.total();
  if (!(h.max_abs > 0) || total <= 0) return h.max_abs;
  const int n = int(h.counts.size());
  const double w = h.bin_width();
  switch (method) {
    case ClipMethod::kMax: return h.max_abs;
    case ClipMethod::kPercentile: {
      OD_CHECK(percentile > 0 && percentile <= 100, "choose_clip: percentile must be in (0, 100], got ", percentile);
      const double want = total * percentile / 100.0;
      double seen = 0;
      for (int i = 0; i < n; ++i) {
        seen += h.counts[i];
        if (seen >= want) return float(double(i + 1) * w);
      }
      return h.max_abs;
    }
    case ClipMethod::kMse: {
      double best = h.max_abs, best_err = expected_sq_error(h, h.max_abs);
      for (int i = std::max(1, n / 16); i < n; ++i) {
        const double clip = double(i) * w, e = expected_sq_error(h, clip);
        if (e < best_err) best_err = e, best = clip;
      }
      return float(best);
    }
  }
  return h.max_abs;
}

std::string Int8Calibration::to_json() const {
  Json scales = Json::object();
  for (const auto& [name, s] : input_scales) scales[name] = double(s);
  return dump_json(Json{{"format", "omnidist-int8-v1"}, {"method", method}, {"percentile", percentile},
                        {"images", images}, {"fp32_stem", fp32_stem}, {"input_scales", scales}});
}

Int8Calibration Int8Calibration::from_json(const std::string& text, const std::string& source) {
  const Json j = parse_json(text, source);
  const Json* f = json_find(j, "format");
  if (!f || !f->is_string() || f->get<std::string>() != "omnidist-int8-v1")
    throw InputError(source, 0, "int8 calibration: not an omnidist-int8-v1 record");
  Int8Calibration c;
  try {
    c.method = j.at("method").get<std::string>();
    c.percentile = j.at("percentile").get<double>();
    c.images = j.at("images").get<int>();
    c.fp32_stem = j.at("fp32_stem").get<int>();
    for (const auto& [name, v] : j.at("input_scales").items()) {
      const double s = v.is_number() ? v.get<double>() : 0.0;
      if (!(s > 0) || !std::isfinite(s))
        throw InputError(source, 0, "int8 calibration: input scale of " + name + " is not a positive number");
      c.input_scales[name] = float(s);
    }
  } catch (const Json::exception& e) {
    throw InputError(source, 0, std::string("int8 calibration: ") + e.what());
  }
  return c;
}

}  // namespace omnidist::model
