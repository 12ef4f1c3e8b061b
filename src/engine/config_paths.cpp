#include "omnidist/engine/config_paths.hpp"

#include <filesystem>

namespace omnidist::engine {
namespace fs = std::filesystem;

const std::vector<std::string>& path_keys() {
  static const std::vector<std::string> k = {"data.dataset", "model.cfg", "model.weights"};
  return k;
}

void absolutize_paths(Config& cfg, const std::vector<std::string>& bases, const std::vector<std::string>& overrides) {
  for (const auto& key : path_keys()) {
    bool overridden = false;
    for (const auto& o : overrides) overridden = overridden || o.rfind(key + "=", 0) == 0;
    if (overridden) continue;
    const std::string v = cfg.get<std::string>(key, "");
    if (v.empty() || fs::path(v).is_absolute()) continue;
    for (const auto& b : bases) {
      const fs::path p = b.empty() ? fs::path(v) : fs::path(b) / v;
      if (fs::exists(p)) {
        cfg.set(key, YAML::Node(fs::absolute(p).lexically_normal().string()));
        break;
      }
    }
  }
}

}  // namespace omnidist::engine
