#include "omnidist/eval/predictions.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/json_io.hpp"

namespace omnidist::eval {

namespace {

double number(const Json& obj, const std::string& key, const std::string& file, long line) {
  const Json* v = json_find(obj, key);
  if (!v) throw InputError(file, line, "missing key \"" + key + "\"");
  if (!v->is_number()) throw InputError(file, line, "\"" + key + "\" must be a number");
  const double x = v->get<double>();
  if (!std::isfinite(x)) throw InputError(file, line, "\"" + key + "\" is not finite");
  return x;
}

bool has_bare_token(const std::string& s, const std::string& tok) {
  bool in_str = false;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '\\' && in_str) {
      ++i;
      continue;
    }
    if (s[i] == '"') in_str = !in_str;
    if (!in_str && s.compare(i, tok.size(), tok) == 0) return true;
  }
  return false;
}

}  // namespace

PredictionMap parse_predictions(const std::string& text, const std::string& file, const std::set<std::string>& images,
                                int nc) {
  PredictionMap out;
  std::istringstream in(text);
  std::string line;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    Json j;
    try {
      j = parse_json(line, "line");
    } catch (const InputError& e) {
      if (has_bare_token(line, "NaN") || has_bare_token(line, "Infinity"))
        throw InputError(file, lineno, "non-finite number (NaN/Infinity is not JSON)");
      std::string msg = e.what();
      if (auto p = msg.find(": "); p != std::string::npos) msg = msg.substr(p + 2);
      throw InputError(file, lineno, "not a JSON object: " + msg);
    }
    if (!j.is_object()) throw InputError(file, lineno, "not a JSON object");

    const Json* im = json_find(j, "image");
    if (!im || !im->is_string()) throw InputError(file, lineno, "\"image\" must be a string (the image stem)");
    std::string stem = im->get<std::string>();
    if (!images.empty() && !images.count(stem)) {
      const std::string alt = std::filesystem::path(stem).stem().string();
      if (!images.count(alt)) throw InputError(file, lineno, "unknown image \"" + stem + "\" (not in the split)");
      stem = alt;
    }

    Detection d;
    const double cls = number(j, "class", file, lineno);
    if (cls != std::floor(cls)) throw InputError(file, lineno, "\"class\" must be an integer");
    // Checked as a double: a class of 7e111 must not reach an integer cast (UB).
    const double hi = nc > 0 ? double(nc) : 1e6 + 1;
    if (!(cls >= 0 && cls < hi))
      throw InputError(file, lineno, fmt::format("class {:g} out of range [0, {:g})", cls, hi));
    d.cls = static_cast<int>(cls);
    d.score = static_cast<float>(number(j, "score", file, lineno));
    if (d.score < 0) throw InputError(file, lineno, "\"score\" must be >= 0");

    const Json* bb = json_find(j, "bbox");
    if (!bb || !bb->is_array() || bb->size() != 4)
      throw InputError(file, lineno, "\"bbox\" must be an array [x1, y1, x2, y2]");
    double b[4];
    for (int k = 0; k < 4; ++k) {
      const Json& v = (*bb)[static_cast<size_t>(k)];
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        throw InputError(file, lineno, "\"bbox\" values must be finite numbers");
      b[k] = v.get<double>();
    }
    if (b[2] < b[0] || b[3] < b[1]) throw InputError(file, lineno, "\"bbox\" has x2 < x1 or y2 < y1");
    d.x1 = float(b[0]), d.y1 = float(b[1]), d.x2 = float(b[2]), d.y2 = float(b[3]);

    const Json* dist = json_find(j, "distance");
    if (dist && !dist->is_null()) {
      const double v = number(j, "distance", file, lineno);
      if (v < 0 && v != -1) throw InputError(file, lineno, "\"distance\" must be >= 0 (or -1 / null for none)");
      d.distance = static_cast<float>(v);
    }
    out[stem].push_back(d);
  }
  return out;
}

PredictionMap read_predictions(const std::string& path, const std::set<std::string>& images, int nc) {
  return parse_predictions(read_file(path), path, images, nc);
}

namespace {
Json prediction_json(const std::string& image, const Detection& d) {
  Json o = {{"image", image}, {"class", d.cls}, {"score", double(d.score)},
            {"bbox", {double(d.x1), double(d.y1), double(d.x2), double(d.y2)}}};
  if (d.distance >= 0) o["distance"] = double(d.distance);
  if (d.distance_scale > 0) o["distance_scale"] = double(d.distance_scale);
  if (d.has_interval()) o["distance_interval"] = {double(d.distance_lo), double(d.distance_hi)};
  return o;
}
}  // namespace

std::string format_prediction(const std::string& image, const Detection& d) {
  return dump_json(prediction_json(image, d));
}

std::string format_prediction(const std::string& image, const Detection& d, const std::string& name, long frame) {
  Json o = prediction_json(image, d);
  if (!name.empty()) o["name"] = name;
  if (frame >= 0) o["frame"] = frame;
  return dump_json(o);
}

}  // namespace omnidist::eval
