#include "omnidist/model/checkpoint_slim.hpp"

#include <sstream>

namespace omnidist::model {

Checkpoint inference_checkpoint(const Checkpoint& full, bool fp16) {
  Checkpoint s;
  const StateDict& w = full.ema.empty() ? full.model : full.ema;
  for (const auto& [k, t] : w) {
    // Anchors stay fp32: they are geometry, not weights (fp16 would round
    // non-dyadic anchor sizes).
    const bool geometry = k.size() >= 7 && (k.rfind("anchors") == k.size() - 7 || k.find("anchor_grid") != std::string::npos);
    s.model[k] = (fp16 && t.is_floating_point() && !geometry) ? t.to(torch::kHalf) : t;
  }
  s.epoch = full.epoch;
  s.config_yaml = full.config_yaml;
  s.strings = full.strings;
  s.strings[kKindKey] = "inference";
  s.strings["weights_precision"] = fp16 ? "fp16" : "fp32";
  for (const char* k : {"best_fitness", "best_epoch"}) {
    auto it = full.scalars.find(k);
    if (it != full.scalars.end()) s.scalars[k] = it->second;
  }
  return s;
}

bool is_inference_checkpoint(const Checkpoint& c) {
  auto it = c.strings.find(kKindKey);
  return it != c.strings.end() && it->second == "inference";
}

std::string join_names(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? "\n" : "") + names[i];
  return s;
}

std::vector<std::string> checkpoint_names(const Checkpoint& c) {
  std::vector<std::string> n;
  auto it = c.strings.find(kNamesKey);
  if (it == c.strings.end() || it->second.empty()) return n;
  std::istringstream is(it->second);
  for (std::string line; std::getline(is, line);) n.push_back(line);
  return n;
}

}  // namespace omnidist::model
