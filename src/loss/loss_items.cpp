#include "omnidist/loss/loss_items.hpp"

#include <ATen/ATen.h>

#include <fmt/format.h>

#include "omnidist/core/error.hpp"

namespace omnidist::loss {

const std::vector<std::string>& LossItems::names() {
  static const std::vector<std::string> n{"box", "obj", "cls", "dist", "height"};
  return n;
}

std::string LossItems::text(const std::vector<double>& per_term) {
  OD_CHECK(per_term.size() == static_cast<size_t>(kCount), "LossItems::text: expected ", kCount, " values, got ",
           per_term.size());
  std::string s;
  for (int64_t k = 0; k < kCount; ++k) s += fmt::format("{}{} {:.4f}", k ? " " : "", names()[k], per_term[k]);
  return s;
}

std::string LossItems::text() const {
  std::vector<double> v;
  for (int64_t k = 0; k < kCount; ++k) v.push_back((*this)[k]);
  return text(v);
}

LossItems LossItems::zeros() { return LossItems{at::zeros({kCount})}; }

void LossItems::add(const at::Tensor& step_items) {
  OD_CHECK(step_items.numel() == kCount, "LossItems: expected ", kCount, " loss items, got ", step_items.numel());
  values += step_items.cpu();
}

double LossItems::operator[](int64_t k) const { return values[k].item<double>(); }

std::vector<std::pair<std::string, double>> LossItems::named(const std::string& prefix, double divisor) const {
  std::vector<std::pair<std::string, double>> out;
  double total = 0;
  for (int64_t k = 0; k < kCount; ++k) {
    const double x = divisor != 0 ? (*this)[k] / divisor : 0.0;
    total += x;
    out.emplace_back(prefix + names()[size_t(k)], x);
  }
  out.emplace_back(prefix + "total", total);
  return out;
}

}  // namespace omnidist::loss
