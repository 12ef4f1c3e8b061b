#pragma once
// YAML configuration: one defaults file (configs/default.yaml, compiled into
// the binary) holds every option with its default; experiment files override
// it, may inherit from others with `base: other.yaml` (or a list), and the
// command line overrides last with `key.sub=value`. A key that is not in the
// defaults is an error naming the key and the file it came from.
#include <yaml-cpp/yaml.h>

#include <map>
#include <string>
#include <vector>

#include "omnidist/core/error.hpp"

namespace omnidist {

class Config {
 public:
  Config() : root_(YAML::NodeType::Map) {}
  explicit Config(YAML::Node root) : root_(std::move(root)) {}

  /// Full loader: defaults ⊕ file (with bases) ⊕ overrides, then validation.
  static Config load(const std::string& path, const std::vector<std::string>& overrides = {});
  /// Defaults only (plus overrides), e.g. for commands run without a file.
  static Config defaults(const std::vector<std::string>& overrides = {});
  /// Parse YAML text (no defaults, no validation); errors name `origin`.
  static Config from_string(const std::string& yaml, const std::string& origin = "<string>");

  bool has(const std::string& key) const;
  /// Typed access by dotted key; ConfigError when missing or of the wrong type.
  template <typename T>
  T get(const std::string& key) const {
    YAML::Node n = lookup(key);
    if (!n || n.IsNull()) throw ConfigError(key, "missing");
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      throw ConfigError(key, "has the wrong type (value: " + YAML::Dump(n) + ")");
    }
  }
  template <typename T>
  T get(const std::string& key, const T& fallback) const {
    YAML::Node n = lookup(key);
    if (!n || n.IsNull()) return fallback;
    return get<T>(key);
  }
  YAML::Node node(const std::string& key) const { return lookup(key); }
  /// Set a value by dotted key (creating maps on the way).
  void set(const std::string& key, const YAML::Node& value);
  /// Apply `key.sub=value` (value parsed as YAML: numbers, bools, [lists]).
  void apply_override(const std::string& assignment);
  /// Resolved YAML text (what a run folder stores as config.yaml).
  std::string dump() const;
  const YAML::Node& root() const { return root_; }
  /// Dotted keys whose values differ between two configs (for --resume).
  static std::vector<std::string> diff(const Config& a, const Config& b,
                                       const std::vector<std::string>& ignore_prefixes = {});
  /// Check every key exists in `schema`; maps whose schema value is `{}` are free-form.
  void validate_against(const Config& schema, const std::map<std::string, std::string>& origins = {}) const;

  /// Text of the built-in configs/default.yaml.
  static const std::string& default_yaml();

 private:
  YAML::Node lookup(const std::string& key) const;
  YAML::Node root_;
};

/// Deep merge: maps merge recursively, everything else in `over` replaces.
YAML::Node merge_yaml(const YAML::Node& base, const YAML::Node& over);

/// Throws InputError(origin, line, ...) when a mapping in `n`, at any depth,
/// holds one key twice: yaml-cpp keeps both, and which one a reader sees
/// depends on how it reads (lookup: the first, merge: the last).
void check_unique_keys(const YAML::Node& n, const std::string& origin);

}  // namespace omnidist
