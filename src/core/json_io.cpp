#include "omnidist/core/json_io.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist {
namespace {

// "[json.exception.parse_error.101] parse error at line 1, column 5: syntax
// error ..." → "syntax error ..." (the position is ours to report).
std::string reason(const Json::exception& e) {
  std::string w = e.what();
  if (auto p = w.find("] "); p != std::string::npos) w = w.substr(p + 2);
  if (w.rfind("parse error", 0) == 0)
    if (auto p = w.find(": "); p != std::string::npos) w = w.substr(p + 2);
  return w;
}

void dump_number(double v, std::string& out) {
  if (!std::isfinite(v)) {
    out += "null";  // JSON has no inf/nan
  } else if (v == std::floor(v) && std::fabs(v) < 1e15) {
    fmt::format_to(std::back_inserter(out), "{}", static_cast<int64_t>(v));
  } else {
    fmt::format_to(std::back_inserter(out), "{:.9g}", v);
  }
}

void dump_compact(const Json& j, std::string& out) {
  switch (j.type()) {
    case Json::value_t::number_float: dump_number(j.get<double>(), out); break;
    case Json::value_t::array: {
      out += '[';
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (it != j.begin()) out += ',';
        dump_compact(*it, out);
      }
      out += ']';
      break;
    }
    case Json::value_t::object: {
      out += '{';
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (it != j.begin()) out += ',';
        out += Json(it.key()).dump();
        out += ':';
        dump_compact(it.value(), out);
      }
      out += '}';
      break;
    }
    // Strings, booleans, null and integers: nlohmann's own text. Invalid
    // UTF-8 (only possible in strings we built) becomes U+FFFD, not an exception.
    default: out += j.dump(-1, ' ', false, Json::error_handler_t::replace);
  }
}

void dump_pretty(const Json& j, int indent, int depth, std::string& out) {
  const std::string pad(static_cast<size_t>(indent * (depth + 1)), ' ');
  const std::string pad_end(static_cast<size_t>(indent * depth), ' ');
  if (j.is_array()) {
    // Arrays of scalars stay on one line (bin edges, thresholds).
    if (std::none_of(j.begin(), j.end(), [](const Json& e) { return e.is_structured(); })) {
      dump_compact(j, out);
      return;
    }
    out += "[\n";
    for (auto it = j.begin(); it != j.end(); ++it) {
      out += pad;
      dump_pretty(*it, indent, depth + 1, out);
      out += std::next(it) != j.end() ? ",\n" : "\n";
    }
    out += pad_end + "]";
  } else if (j.is_object() && !j.empty()) {
    out += "{\n";
    for (auto it = j.begin(); it != j.end(); ++it) {
      out += pad + Json(it.key()).dump() + ": ";
      dump_pretty(it.value(), indent, depth + 1, out);
      out += std::next(it) != j.end() ? ",\n" : "\n";
    }
    out += pad_end + "}";
  } else {
    dump_compact(j, out);
  }
}

}  // namespace

Json parse_json(const std::string& text, const std::string& file) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.byte counts the characters read, the offending one included.
    const size_t at = std::min(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const long line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n');
    const size_t nl = at == 0 ? std::string::npos : text.rfind('\n', at - 1);
    const size_t column = nl == std::string::npos ? at + 1 : at - nl;
    throw InputError(file, line, fmt::format("JSON: {} (column {})", reason(e), column));
  } catch (const Json::exception& e) {  // e.g. a number too large for a double: no position
    throw InputError(file, 0, "JSON: " + reason(e));
  }
}

Json read_json_file(const std::string& path) { return parse_json(read_file(path), path); }

std::string dump_json(const Json& j) {
  std::string out;
  dump_compact(j, out);
  return out;
}

std::string pretty_json(const Json& j, int indent) {
  std::string out;
  dump_pretty(j, indent, 0, out);
  out += "\n";
  return out;
}

void write_json_file(const std::string& path, const Json& j) { write_file_atomic(path, pretty_json(j)); }

const Json* json_find(const Json& j, const std::string& key) {
  if (!j.is_object()) return nullptr;
  auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

}  // namespace omnidist
