#include "omnidist/engine/epoch_metrics.hpp"

#include <algorithm>

namespace omnidist::engine {

void EpochMetrics::put(const std::string& key, double value) {
  auto it = std::find_if(values_.begin(), values_.end(), [&](const auto& kv) { return kv.first == key; });
  if (it == values_.end())
    values_.emplace_back(key, value);
  else
    it->second = value;
}

void EpochMetrics::put(const Values& values) {
  for (const auto& [k, v] : values) put(k, v);
}

void EpochMetrics::put_text(const std::string& key, const std::string& text) {
  auto it = std::find_if(texts_.begin(), texts_.end(), [&](const auto& kv) { return kv.first == key; });
  if (it == texts_.end())
    texts_.emplace_back(key, text);
  else
    it->second = text;
}

std::optional<double> EpochMetrics::get(const std::string& key) const {
  for (const auto& [k, v] : values_)
    if (k == key) return v;
  return std::nullopt;
}

}  // namespace omnidist::engine
