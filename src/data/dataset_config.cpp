#include "omnidist/data/dataset_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/text.hpp"

namespace fs = std::filesystem;

namespace omnidist::data {

std::string DatasetConfig::resolve(const std::string& rel) const {
  if (rel.empty()) return rel;
  fs::path p(rel);
  if (p.is_absolute() || root.empty()) return p.lexically_normal().string();
  return (fs::path(root) / p).lexically_normal().string();
}

std::string DatasetConfig::split_path(const std::string& split) const {
  auto it = splits.find(split);
  if (it == splits.end() || it->second.empty())
  {
    std::vector<std::string> have;
    for (const auto& [name, path] : splits)
      if (!path.empty()) have.push_back(name);
    std::string list;
    for (const auto& h : have) list += (list.empty() ? "" : ", ") + h;
    throw Error("the dataset has no '" + split + "' split (it has " + (list.empty() ? "none" : list) + "; root " +
                root + ")" + did_you_mean(split, have));
  }
  return resolve(it->second);
}

std::string DatasetConfig::calibration_path() const { return resolve(calibration); }

namespace {

// Typed reads of dataset-file values. A value of the wrong type
// (`nc: 99999999999999999999`, `train: [a, b]`) names its key and value, not just "bad
// conversion".
struct ConfigReader {
  const std::string& file;

  ConfigError err(const std::string& key, const std::string& msg) const {
    return ConfigError(key, msg + " (in " + file + ")");
  }
  int as_int(const YAML::Node& n, const std::string& key) const {
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      throw err(key, "must be a whole number within int, got '" + YAML::Dump(n) + "'");
    }
  }
  std::string as_string(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) throw err(key, "must be a string, got '" + YAML::Dump(n) + "'");
    return n.as<std::string>();
  }
};

void check_known_keys(YAML::Node& y, const ConfigReader& r) {
  static const std::set<std::string> kKnown = {"path", "names", "nc", "train", "val",
                                               "test", "d_max", "projection", "calibration",
                                               "distance", "meta", "info", "download"};
  for (auto kv : y) {
    auto key = kv.first.as<std::string>();
    if (!kKnown.count(key)) throw r.err(key, "unknown key");
  }
}

// `names` as a list or as a YOLOv8-style id map, checked against `nc` when given.
void read_names(YAML::Node& y, const ConfigReader& r, DatasetConfig& c) {
  auto names = y["names"];
  if (!names) throw r.err("names", "missing (list of class names)");
  if (names.IsSequence()) {
    for (auto n : names) c.names.push_back(r.as_string(n, "names"));
  } else if (names.IsMap()) {  // YOLOv8 style {0: person, 1: car}
    std::map<int, std::string> m;
    for (auto kv : names) m[r.as_int(kv.first, "names")] = r.as_string(kv.second, "names");
    int i = 0;
    for (auto& [k, v] : m) {
      if (k != i++) throw r.err("names", "class ids must be 0..nc-1 without gaps");
      c.names.push_back(v);
    }
  } else {
    throw r.err("names", "expected a list of class names");
  }
  if (c.names.empty()) throw r.err("names", "needs at least one class");
  if (y["nc"] && r.as_int(y["nc"], "nc") != c.nc())
    throw r.err("nc", std::to_string(r.as_int(y["nc"], "nc")) + " does not match the " +
                          std::to_string(c.nc()) + " names");
}

float read_d_max(YAML::Node& y, const ConfigReader& r) {
  if (!y["d_max"]) throw r.err("d_max", "missing (maximum distance in metres)");
  double d_max = 0;
  try {
    d_max = y["d_max"].as<double>();
  } catch (const YAML::Exception&) {
    throw r.err("d_max", "must be a number (metres)");
  }
  // .inf passes `> 0` but turns every normalised distance target into 0.
  if (!(d_max > 0) || !std::isfinite(float(d_max))) throw r.err("d_max", "must be a finite number > 0");
  return float(d_max);
}

// projection, calibration, distance, meta and info; each keeps its default when absent.
void read_optional_keys(YAML::Node& y, const ConfigReader& r, DatasetConfig& c) {
  if (y["projection"]) c.projection = r.as_string(y["projection"], "projection");
  if (c.projection != "fisheye" && c.projection != "equirect")
    throw r.err("projection", "must be fisheye or equirect, got '" + c.projection + "'");
  if (y["calibration"] && !y["calibration"].IsNull())
    c.calibration = r.as_string(y["calibration"], "calibration");
  if (y["distance"]) c.distance = r.as_string(y["distance"], "distance");
  if (c.distance != "ground" && c.distance != "slant")
    throw r.err("distance", "must be ground or slant, got '" + c.distance + "'");
  if (y["meta"] && !y["meta"].IsNull()) c.meta = r.as_string(y["meta"], "meta");
  if (auto info = y["info"]) {
    if (!info.IsMap()) throw r.err("info", "expected a mapping of strings");
    for (auto kv : info) c.info[r.as_string(kv.first, "info")] = r.as_string(kv.second, "info." + kv.first.Scalar());
  }
}

}  // namespace

DatasetConfig parse_dataset_config(const std::string& text, const std::string& root,
                                   const std::string& file) {
  YAML::Node y;
  try {
    y = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(file, e.mark.line + 1, std::string("YAML: ") + e.msg);
  }
  if (!y.IsMap()) throw InputError(file, 0, "dataset file must be a YAML mapping");
  check_unique_keys(y, file);
  const ConfigReader r{file};
  DatasetConfig c;
  c.root = root;
  try {
    check_known_keys(y, r);
    if (y["path"] && !y["path"].IsNull()) {
      fs::path p(r.as_string(y["path"], "path"));
      c.root = p.is_absolute() ? p.string() : (fs::path(root) / p).lexically_normal().string();
    }
    read_names(y, r, c);
    for (const char* s : {"train", "val", "test"})
      if (y[s] && !y[s].IsNull()) c.splits[s] = r.as_string(y[s], s);
    if (c.splits.empty()) throw r.err("train", "no split given (train/val/test)");
    c.d_max = read_d_max(y, r);
    read_optional_keys(y, r, c);
  } catch (const YAML::Exception& e) {
    throw InputError(file, e.mark.line + 1, std::string("YAML: ") + e.msg);
  }
  return c;
}

DatasetConfig read_dataset_config(const std::string& path) {
  fs::path p(path);
  if (fs::is_directory(p)) p /= "dataset.yaml";
  if (!fs::exists(p)) throw InputError(p.string(), 0, "dataset file not found");
  auto root = p.parent_path().string();
  if (root.empty()) root = ".";
  return parse_dataset_config(read_file(p.string()), root, p.string());
}

std::string format_dataset_config(const DatasetConfig& c) {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "names" << YAML::Value << YAML::Flow << c.names;
  e << YAML::Key << "nc" << YAML::Value << c.nc();
  for (const char* s : {"train", "val", "test"}) {
    auto it = c.splits.find(s);
    if (it != c.splits.end()) e << YAML::Key << s << YAML::Value << it->second;
  }
  e << YAML::Key << "d_max" << YAML::Value << c.d_max;
  e << YAML::Key << "projection" << YAML::Value << c.projection;
  if (!c.calibration.empty()) e << YAML::Key << "calibration" << YAML::Value << c.calibration;
  e << YAML::Key << "distance" << YAML::Value << c.distance;
  e << YAML::Key << "meta" << YAML::Value << c.meta;
  if (!c.info.empty()) {
    e << YAML::Key << "info" << YAML::Value << YAML::BeginMap;
    for (auto& [k, v] : c.info) e << YAML::Key << k << YAML::Value << v;
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void write_dataset_config(const std::string& path, const DatasetConfig& c) {
  auto parent = fs::path(path).parent_path();
  if (!parent.empty()) make_dirs(parent.string());
  write_file_atomic(path, format_dataset_config(c));
}

}  // namespace omnidist::data
