#include "omnidist/core/config_resume.hpp"

#include <set>

namespace omnidist {

std::vector<std::string> resume_config_diff(const Config& saved, const Config& live,
                                            const std::vector<std::string>& ignore) {
  const auto changed = Config::diff(Config::defaults(), live, ignore);
  const std::set<std::string> non_default(changed.begin(), changed.end());
  std::vector<std::string> out;
  for (auto& k : Config::diff(saved, live, ignore))
    if (saved.has(k) || non_default.count(k)) out.push_back(k);
  return out;
}

}  // namespace omnidist
