#include "omnidist/core/config.hpp"

#include <filesystem>
#include <functional>
#include <set>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/text.hpp"

namespace fs = std::filesystem;

namespace omnidist {

extern const char* const kDefaultConfigYaml;  // generated from configs/default.yaml

const std::string& Config::default_yaml() {
  static const std::string s = kDefaultConfigYaml;
  return s;
}

namespace {

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string p;
  while (std::getline(ss, p, '.')) {
    if (p.empty()) throw ConfigError(key, "empty component in dotted key");
    parts.push_back(p);
  }
  return parts;
}

YAML::Node parse_yaml(const std::string& text, const std::string& origin) {
  try {
    YAML::Node n = YAML::Load(text);
    if (!n || n.IsNull()) return YAML::Node(YAML::NodeType::Map);
    if (!n.IsMap()) throw InputError(origin, 0, "top level must be a mapping of keys");
    check_unique_keys(n, origin);
    return n;
  } catch (const YAML::Exception& e) {
    throw InputError(origin, e.mark.line + 1, std::string("YAML syntax error: ") + e.msg);
  }
}

// Record which file set each leaf key, for error messages.
void note_origins(const YAML::Node& n, const std::string& prefix, const std::string& file,
                  std::map<std::string, std::string>& origins) {
  if (!n.IsMap()) {
    origins[prefix] = file;
    return;
  }
  for (auto it : n) {
    std::string k = it.first.as<std::string>();
    std::string full = prefix.empty() ? k : prefix + "." + k;
    origins[full] = file;
    note_origins(it.second, full, file, origins);
  }
}

YAML::Node load_with_bases(const std::string& path, std::set<std::string>& stack,
                           std::map<std::string, std::string>& origins) {
  std::string canon = fs::weakly_canonical(path).string();
  if (stack.count(canon)) throw InputError(path, 0, "circular `base:` inheritance");
  if (!fs::exists(path)) throw InputError(path, 0, "config file not found");
  // Not a FIFO or /dev/zero: read_file would block or never end.
  if (!fs::is_regular_file(path)) throw InputError(path, 0, "config is not a regular file");
  stack.insert(canon);
  YAML::Node n = parse_yaml(read_file(path), path);
  YAML::Node merged(YAML::NodeType::Map);
  if (n["base"]) {
    std::vector<std::string> bases;
    if (n["base"].IsSequence())
      bases = n["base"].as<std::vector<std::string>>();
    else
      bases.push_back(n["base"].as<std::string>());
    for (auto& b : bases) {
      fs::path bp = fs::path(path).parent_path() / b;
      merged = merge_yaml(merged, load_with_bases(bp.string(), stack, origins));
    }
    n.remove("base");
  }
  note_origins(n, "", path, origins);
  stack.erase(canon);
  return merge_yaml(merged, n);
}

}  // namespace

void check_unique_keys(const YAML::Node& n, const std::string& origin) {
  if (n.IsSequence()) {
    for (const auto& e : n) check_unique_keys(e, origin);
    return;
  }
  if (!n.IsMap()) return;
  std::map<std::string, int> first_line;
  for (const auto& it : n) {
    const int line = it.first.Mark().line + 1;
    if (it.first.IsScalar()) {
      const auto [at, fresh] = first_line.emplace(it.first.Scalar(), line);
      if (!fresh)
        throw InputError(origin, line,
                         "key '" + it.first.Scalar() + "' appears twice in one mapping (first at line " +
                             std::to_string(at->second) + "); keep one");
    }
    check_unique_keys(it.second, origin);
  }
}

YAML::Node merge_yaml(const YAML::Node& base, const YAML::Node& over) {
  if (!base || !base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (auto it : over) {
    std::string k = it.first.as<std::string>();
    if (out[k] && out[k].IsMap() && it.second.IsMap())
      out[k] = merge_yaml(out[k], it.second);
    else
      out[k] = YAML::Clone(it.second);
  }
  return out;
}

Config Config::from_string(const std::string& yaml, const std::string& origin) {
  return Config(parse_yaml(yaml, origin));
}

YAML::Node Config::lookup(const std::string& key) const {
  YAML::Node cur = YAML::Clone(root_);  // avoid yaml-cpp's insert-on-read
  for (auto& p : split_key(key)) {
    if (!cur.IsMap()) return YAML::Node();
    YAML::Node next = cur[p];
    if (!next) return YAML::Node();
    cur = next;
  }
  return cur;
}

bool Config::has(const std::string& key) const {
  YAML::Node n = lookup(key);
  return n && !n.IsNull();
}

void Config::set(const std::string& key, const YAML::Node& value) {
  auto parts = split_key(key);
  std::function<void(YAML::Node, size_t)> rec = [&](YAML::Node n, size_t i) {
    if (i + 1 == parts.size()) {
      n[parts[i]] = value;
      return;
    }
    // A section written as a scalar, a list or nothing (`train: 5`, `train:`)
    // is an error naming it, never silently replaced by the keys set under it.
    if (n[parts[i]] && !n[parts[i]].IsMap()) {
      std::string section;
      for (size_t k = 0; k <= i; ++k) section += (k ? "." : "") + parts[k];
      const auto& v = n[parts[i]];
      const std::string what = v.IsNull() ? "nothing (null)" : v.IsSequence() ? "a list" : "'" + YAML::Dump(v) + "'";
      throw ConfigError(section, "is a section (it holds " + key + "), but the config gives it " + what +
                                     ": write its keys under it, e.g. " + section + ":\n  " + parts[i + 1] + ": ...");
    }
    if (!n[parts[i]]) n[parts[i]] = YAML::Node(YAML::NodeType::Map);
    rec(n[parts[i]], i + 1);
  };
  rec(root_, 0);
}

void Config::apply_override(const std::string& a) {
  auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError(a, "override must look like key.sub=value");
  std::string key = a.substr(0, eq), val = a.substr(eq + 1);
  YAML::Node v;
  try {
    v = YAML::Load(val.empty() ? "''" : val);
  } catch (const YAML::Exception& e) {
    throw ConfigError(key, "cannot parse override value '" + val + "': " + e.msg);
  }
  set(key, v);
}

std::string Config::dump() const {
  YAML::Emitter out;
  out << root_;
  return std::string(out.c_str()) + "\n";
}

void Config::validate_against(const Config& schema, const std::map<std::string, std::string>& origins) const {
  std::function<void(const YAML::Node&, const YAML::Node&, const std::string&)> rec =
      [&](const YAML::Node& n, const YAML::Node& s, const std::string& prefix) {
        if (!n.IsMap()) return;
        if (s.IsMap() && s.size() == 0) return;  // free-form section
        for (auto it : n) {
          std::string k = it.first.as<std::string>();
          std::string full = prefix.empty() ? k : prefix + "." + k;
          YAML::Node sk = s.IsMap() ? s[k] : YAML::Node();
          if (!sk) {
            std::string where;
            auto o = origins.find(full);
            if (o != origins.end()) where = " (set in " + o->second + ")";
            // Suggest keys in the same section.
            std::vector<std::string> keys;
            if (s.IsMap())
              for (auto si : s) keys.push_back(si.first.as<std::string>());
            std::string known;
            for (const auto& sk_name : keys) known += (known.empty() ? "" : ", ") + sk_name;
            throw ConfigError(full, "unknown key" + where + did_you_mean(k, keys) + "; known keys here: " + known);
          }
          // A section must stay a mapping: `train: 5` (or an empty `train:`)
          // would otherwise replace every inherited train.* option.
          if (sk.IsMap() && !it.second.IsMap())
            throw ConfigError(full, "is a section and must be a mapping of keys, got '" + YAML::Dump(it.second) + "'" +
                                        (origins.count(full) ? " (set in " + origins.at(full) + ")" : ""));
          if (!sk.IsMap() && it.second.IsMap())
            throw ConfigError(full, "takes a value, not a mapping" +
                                        (origins.count(full) ? " (set in " + origins.at(full) + ")" : std::string()));
          if (it.second.IsMap() && sk.IsMap()) rec(it.second, sk, full);
        }
      };
  rec(root_, schema.root_, "");
}

Config Config::defaults(const std::vector<std::string>& overrides) try {
  Config schema = from_string(default_yaml(), "configs/default.yaml");
  Config c(YAML::Clone(schema.root_));
  Config ov;
  for (auto& o : overrides) ov.apply_override(o);
  std::map<std::string, std::string> origins;
  note_origins(ov.root_, "", "command line", origins);
  ov.validate_against(schema, origins);
  c.root_ = merge_yaml(c.root_, ov.root_);
  check_config_ranges(c);
  return c;
} catch (const YAML::Exception& e) {
  throw InputError("command line", 0, std::string("unusable override: ") + e.msg);
}

Config Config::load(const std::string& path, const std::vector<std::string>& overrides) try {
  Config schema = from_string(default_yaml(), "configs/default.yaml");
  std::set<std::string> stack;
  std::map<std::string, std::string> origins;
  Config user(load_with_bases(path, stack, origins));
  for (auto& o : overrides) {
    user.apply_override(o);
    origins[o.substr(0, o.find('='))] = "command line";
  }
  user.validate_against(schema, origins);
  Config merged(merge_yaml(schema.root_, user.root_));
  check_config_ranges(merged);
  return merged;
} catch (const YAML::Exception& e) {
  // e.g. a non-string key (`[a]: 1`) or `base: {x: 1}`: still name the file.
  throw InputError(path, e.mark.line + 1, std::string("unusable YAML: ") + e.msg);
}

std::vector<std::string> Config::diff(const Config& a, const Config& b,
                                      const std::vector<std::string>& ignore) {
  std::vector<std::string> out;
  std::function<void(const YAML::Node&, const YAML::Node&, const std::string&)> rec =
      [&](const YAML::Node& x, const YAML::Node& y, const std::string& prefix) {
        for (auto& ig : ignore)
          if (!prefix.empty() && prefix.rfind(ig, 0) == 0) return;
        if (x && y && x.IsMap() && y.IsMap()) {
          std::set<std::string> keys;
          for (auto it : x) keys.insert(it.first.as<std::string>());
          for (auto it : y) keys.insert(it.first.as<std::string>());
          for (auto& k : keys) rec(x[k], y[k], prefix.empty() ? k : prefix + "." + k);
          return;
        }
        std::string dx = x ? YAML::Dump(x) : "<absent>", dy = y ? YAML::Dump(y) : "<absent>";
        if (dx != dy) out.push_back(prefix);
      };
  rec(a.root_, b.root_, "");
  return out;
}

}  // namespace omnidist
