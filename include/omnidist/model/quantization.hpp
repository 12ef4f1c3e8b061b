#pragma once
// The arithmetic of int8 post-training quantization, without torch, so it can
// be checked by hand: symmetric int8 scales, quantize / dequantize, the
// histogram of a convolution input's |x| seen during calibration, and the
// clip chosen from it (docs/performance.md "int8 inference").
//
//   AbsHistogram h(max_abs);           // pass 2 of calibration
//   h.add(values);                     // every batch
//   float clip = choose_clip(h, ClipMethod::kMse);
//   float scale = symmetric_scale(clip);   // x ≈ scale · q, q ∈ [-127, 127]
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace omnidist::model {

/// The scale maps the clip to 127 (symmetric, zero point 0, as TensorRT's
/// int8 wants); codes saturate to [-128, 127] as ONNX QuantizeLinear and
/// oneDNN's reorders do.
inline constexpr int kInt8Max = 127;

/// The step of a symmetric int8 grid covering [-clip, clip]: clip / 127.
/// A zero or non-finite clip (a tensor that was all zeros) gives 1.
float symmetric_scale(float clip);
/// round-half-to-even(x / scale), saturated to [-128, 127].
int8_t quantize_value(float x, float scale);
inline float dequantize_value(int8_t q, float scale) { return float(q) * scale; }

/// Weights quantized per output channel: one scale per row of `w`
/// (rows × cols, row-major), scale = max|row| / 127.
std::vector<float> per_channel_scales(const float* w, int64_t rows, int64_t cols);

/// How a convolution input's clip is chosen from its |x| histogram.
enum class ClipMethod {
  kMax,         ///< the largest |x| seen
  kPercentile,  ///< the `percentile` of |x|
  kMse,         ///< the clip with the least expected squared error (rounding below it, clipping above)
};
/// "max" | "percentile" | "mse"; throws naming the value otherwise.
ClipMethod parse_clip_method(const std::string& s);
const char* clip_method_name(ClipMethod m);

/// Counts of |x| in `bins` equal bins over [0, max_abs] (the maximum from
/// calibration's first pass; larger values land in the last bin).
struct AbsHistogram {
  explicit AbsHistogram(float max_abs = 0, int bins = 2048);
  float max_abs;
  std::vector<double> counts;
  double bin_width() const { return counts.empty() ? 0.0 : double(max_abs) / double(counts.size()); }
  double total() const;
  void add(const float* values, int64_t n);
  /// Adds counts made elsewhere over the same bins (torch::histc).
  void add_counts(const std::vector<double>& c);
};

/// The clip for `h` by `method` (`percentile` in (0, 100] for kPercentile).
/// kMse tries every bin edge from 1/16 of the range up and keeps the one with
/// the least Σ count · error², error² being step²/12 for a value below the
/// clip (rounding) and (|x| − clip)² above it (saturation).
float choose_clip(const AbsHistogram& h, ClipMethod method, double percentile = 99.99);

/// What calibration found for a model: the input scale of every quantized
/// convolution, by module name ("model.3.conv" style), and how it was made.
/// Stored in checkpoints as JSON (model/checkpoint.hpp kInt8CalibrationKey).
struct Int8Calibration {
  std::string method = "mse";
  double percentile = 99.99;
  int images = 0;        ///< images it was calibrated on
  int fp32_stem = 0;     ///< leading layers left in fp32
  std::map<std::string, float> input_scales;
  /// {"format": "omnidist-int8-v1", ...}; from_json throws InputError naming
  /// `source` for another format or a missing or non-positive scale.
  std::string to_json() const;
  static Int8Calibration from_json(const std::string& text, const std::string& source);
};

}  // namespace omnidist::model
