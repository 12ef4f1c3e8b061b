#pragma once
// The loss terms a step reports beside its total (LossResult::items): their
// names, their count, and their values — one step's, or a sum over steps.
// The trainer's per-epoch sums and the validation averages are LossItems.
#include <ATen/core/Tensor.h>

#include <string>
#include <utility>
#include <vector>

namespace omnidist::loss {

struct LossItems {
  static constexpr int64_t kCount = 5;
  /// box, obj, cls, dist, height: the order of `values`.
  static const std::vector<std::string>& names();

  at::Tensor values;  ///< [kCount] float32 on the CPU

  /// All terms zero (a sum about to start).
  static LossItems zeros();
  /// values += one step's items (any device).
  void add(const at::Tensor& step_items);
  double operator[](int64_t k) const;
  /// "<prefix><name>" = values[k] / divisor for each term (0 when divisor is
  /// 0), then "<prefix>total" = their sum: a results.csv group (train/, val/).
  std::vector<std::pair<std::string, double>> named(const std::string& prefix, double divisor = 1.0) const;
  /// "box 0.0123 obj 0.0456 ...": one value per term, in names() order (the
  /// progress bar's losses, the log's gains).
  static std::string text(const std::vector<double>& per_term);
  std::string text() const;
};

}  // namespace omnidist::loss
