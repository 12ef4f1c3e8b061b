#pragma once
// The files tests/api/make_fixture.sh makes (ctest fixture api_checkpoint):
// the tiny checkpoint, the images and frames, the settings, and the command
// line's results the public API is compared with.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_paths.hpp"

namespace omnidist::test {

struct ApiFixture {
  std::filesystem::path dir;
  std::map<std::string, std::string> env;  ///< settings.env: CONF, TRACK, FPS, WEIGHTS, IMAGES, FRAMES, DATA

  static ApiFixture open() {
    ApiFixture f;
    const char* e = std::getenv("OMNIDIST_API_FIXTURE");
    f.dir = e && *e ? e : std::filesystem::path(OMNIDIST_BINARY_DIR) / "api_fixture";
    std::ifstream in(f.dir / "settings.env");
    for (std::string line; std::getline(in, line);) {
      const auto eq = line.find('=');
      if (eq == std::string::npos) continue;
      std::string v = line.substr(eq + 1);
      if (v.size() >= 2 && v.front() == '"' && v.back() == '"') v = v.substr(1, v.size() - 2);
      f.env[line.substr(0, eq)] = v;
    }
    return f;
  }
  bool ready() const { return env.count("WEIGHTS") && std::filesystem::exists(env.at("WEIGHTS")); }
  std::string get(const std::string& k) const { return env.at(k); }
  /// TRACK: the track.* overrides, one word each.
  std::vector<std::string> track_overrides() const {
    std::vector<std::string> out;
    std::string w;
    for (char c : get("TRACK") + " ") {
      if (c == ' ') {
        if (!w.empty()) out.push_back(w);
        w.clear();
      } else {
        w += c;
      }
    }
    return out;
  }
};

/// The JSON lines of a file, in order.
inline std::vector<nlohmann::json> read_json_lines(const std::filesystem::path& p) {
  std::vector<nlohmann::json> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

/// A JSON number written with 9 significant digits as the float it came from.
inline float as_float(const nlohmann::json& j) { return static_cast<float>(j.get<double>()); }

}  // namespace omnidist::test
