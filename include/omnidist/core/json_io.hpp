#pragma once
// JSON values are nlohmann::json; this adds what the project needs on top:
// parse errors as InputError(file, line) and one writer whose number format
// never changes (integers bare, other numbers as %.9g, NaN/inf as null), so
// metrics.json, results and JSONL stay byte-stable across library versions.
//
//   Json j = read_json_file("runs/x/metrics.json");
//   if (const Json* m = json_find(j, "overall")) use(json_find(*m, "abs_err"));
//   write_json_file("out/metrics.json", j);
#include <nlohmann/json.hpp>
#include <string>

namespace omnidist {

using Json = nlohmann::json;

/// Parses `text`; InputError(file, line, "JSON: ... (column C)") at the first error.
Json parse_json(const std::string& text, const std::string& file = "<json>");
/// read_file + parse_json; errors name `path`.
Json read_json_file(const std::string& path);

/// One line, no spaces, keys sorted.
std::string dump_json(const Json& j);
/// Indented, keys sorted, arrays of scalars on one line, a final newline.
std::string pretty_json(const Json& j, int indent = 2);
/// pretty_json(j) written atomically (core/atomic_file.hpp).
void write_json_file(const std::string& path, const Json& j);

/// Member `key` of an object; nullptr when absent or when `j` is no object.
const Json* json_find(const Json& j, const std::string& key);

}  // namespace omnidist
