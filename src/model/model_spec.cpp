#include "omnidist/model/model_spec.hpp"

#include "omnidist/core/text.hpp"

#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "omnidist/core/error.hpp"

namespace omnidist::model {
namespace {

int line_of(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

// Flattens a scalar or a (nested) flow sequence into its YAML spelling so the
// builder can interpret it ("[5, 9, 13]" stays readable in the layer table).
std::string spell(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  if (n.IsNull()) return "None";
  if (n.IsSequence()) {
    std::string s = "[";
    for (std::size_t i = 0; i < n.size(); ++i) s += (i ? ", " : "") + spell(n[i]);
    return s + "]";
  }
  return "?";
}

void parse_rows(const YAML::Node& list, const std::string& section, const std::string& src,
                ModelSpec& spec) {
  if (!list || !list.IsSequence())
    throw InputError(src, list ? line_of(list) : 0, "'" + section + "' must be a list of [from, number, module, args]");
  for (const auto& row : list) {
    const int line = line_of(row);
    const std::string where = section + " row " + std::to_string(spec.layers.size());
    if (!row.IsSequence() || row.size() != 4)
      throw InputError(src, line, where + ": expected [from, number, module, args]");
    LayerSpec L;
    L.line = line;
    try {
      if (row[0].IsSequence()) {
        for (const auto& f : row[0]) L.from.push_back(f.as<int>());
      } else {
        L.from.push_back(row[0].as<int>());
      }
      L.number = row[1].as<int>();
    } catch (const YAML::Exception&) {
      throw InputError(src, line, where + ": 'from' and 'number' must be integers");
    }
    if (L.from.empty()) throw InputError(src, line, where + ": empty 'from'");
    if (L.number < 1) throw InputError(src, line, where + ": 'number' must be >= 1");
    if (!row[2].IsScalar()) throw InputError(src, line, where + ": module must be a name");
    L.module = row[2].Scalar();
    if (!row[3].IsSequence()) throw InputError(src, line, where + ": args must be a list");
    for (const auto& a : row[3]) L.args.push_back(spell(a));
    const int idx = static_cast<int>(spec.layers.size());
    for (int f : L.from)
      if (f >= idx || (f < 0 && idx + f < -1) || (f < -1 && idx + f < 0))
        throw InputError(src, line, where + ": 'from' index " + std::to_string(f) +
                                        " does not name an earlier layer");
    spec.layers.push_back(std::move(L));
  }
}

}  // namespace

ModelSpec parse_model_spec(const std::string& text, const std::string& src) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(src, e.mark.line + 1, "YAML syntax: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(src, 0, "model YAML must be a mapping");
  static const char* known[] = {"nc", "depth_multiple", "width_multiple", "anchors", "backbone", "head"};
  for (const auto& kv : root) {
    const std::string k = kv.first.Scalar();
    bool ok = false;
    for (auto* n : known) ok = ok || k == n;
    if (!ok) throw InputError(src, line_of(kv.first), "unknown key '" + k + "'");
  }
  ModelSpec spec;
  spec.source = src;
  auto num = [&](const char* key, double fb) {
    if (!root[key]) return fb;
    try {
      return root[key].as<double>();
    } catch (const YAML::Exception&) {
      throw InputError(src, line_of(root[key]), std::string("'") + key + "' must be a number");
    }
  };
  spec.nc = static_cast<int>(num("nc", 80));
  spec.depth_multiple = num("depth_multiple", 1.0);
  spec.width_multiple = num("width_multiple", 1.0);
  if (spec.nc < 1) throw InputError(src, line_of(root["nc"]), "'nc' must be >= 1");
  const YAML::Node a = root["anchors"];
  if (!a || !a.IsSequence() || a.size() == 0)
    throw InputError(src, a ? line_of(a) : 0, "'anchors' must list one row of w,h pairs per level");
  for (const auto& lvl : a) {
    if (!lvl.IsSequence() || lvl.size() == 0 || lvl.size() % 2)
      throw InputError(src, line_of(lvl), "an anchors row needs an even number of values (w,h pairs)");
    std::vector<double> v;
    for (const auto& x : lvl) {
      try {
        v.push_back(x.as<double>());
      } catch (const YAML::Exception&) {
        throw InputError(src, line_of(x), "anchor values must be numbers");
      }
    }
    if (!spec.anchors.empty() && v.size() != spec.anchors[0].size())
      throw InputError(src, line_of(lvl), "every anchors row needs the same number of anchors");
    spec.anchors.push_back(std::move(v));
  }
  parse_rows(root["backbone"], "backbone", src, spec);
  spec.backbone_size = static_cast<int>(spec.layers.size());
  parse_rows(root["head"], "head", src, spec);
  return spec;
}

ModelSpec load_model_spec(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot open model YAML");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_model_spec(strip_utf8_bom(ss.str()), path);
}

std::string resolve_model_cfg(const std::string& cfg) {
  namespace fs = std::filesystem;
  std::vector<std::string> tried;
  auto candidates = [&](const std::string& base) {
    std::vector<std::string> c = {base + "/" + cfg, base + "/configs/models/" + cfg,
                                  base + "/configs/models/" + cfg + ".yaml"};
    return c;
  };
  if (fs::is_regular_file(cfg)) return cfg;
  tried.push_back(cfg);
  // The working folder, then $OMNIDIST_HOME, then the source tree the binary
  // was built from (so `omnidist` works from any folder).
  std::vector<std::string> bases = {"."};
  if (const char* home = std::getenv("OMNIDIST_HOME"); home && *home) bases.push_back(home);
#ifdef OMNIDIST_SOURCE_DIR_DEFAULT
  bases.push_back(OMNIDIST_SOURCE_DIR_DEFAULT);
#endif
  for (const auto& b : bases)
    for (const auto& c : candidates(b)) {
      if (fs::is_regular_file(c)) return c;
      tried.push_back(c);
    }
  std::string msg = "model config '" + cfg + "' not found; looked at:";
  for (auto& t : tried) msg += " " + t;
  throw Error(msg);
}

}  // namespace omnidist::model
