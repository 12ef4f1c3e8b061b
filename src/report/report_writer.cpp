#include "omnidist/report/report_writer.hpp"

#include <filesystem>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/report/paper_tables.hpp"

namespace omnidist::report {

namespace fs = std::filesystem;
using data::Json;

std::vector<std::string> parse_formats(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string f;
  while (std::getline(ss, f, ',')) {
    if (f.empty()) continue;
    if (f != "md" && f != "tex" && f != "csv" && f != "html")
      throw Error("--format: unknown format '" + f + "' (md, tex, csv, html)");
    out.push_back(f);
  }
  if (out.empty()) throw Error("--format: no format given (md, tex, csv, html)");
  return out;
}

namespace {

std::string jstr(const Json& j, const std::string& k) {
  const Json* v = j.find(k);
  if (!v) return "?";
  if (v->is_string()) return v->as_string();
  if (v->is_number()) return shift_key(v->as_number());
  return v->dump();
}

std::string title(const AblationResults& r) {
  const Json* n = r.manifest.find("name");
  return "Ablation " + (n && n->is_string() ? n->as_string() : fs::path(r.dir).filename().string());
}

std::string budget_line(const AblationResults& r) {
  const Json* b = r.manifest.find("train_overrides");
  if (!b || !b->is_array() || !b->size()) return "";
  std::string s = "Training overrides of every variant:";
  for (const auto& v : b->as_array()) s += " `" + v.as_string() + "`";
  return s;
}

// Plots of the unshifted evaluation of every model, relative to `out`.
std::vector<std::pair<std::string, std::string>> plots(const AblationResults& r, const std::string& out) {
  std::vector<std::pair<std::string, std::string>> p;
  for (const auto& m : r.models) {
    const MetricsFile* f = m.at_shift(0);
    if (!f) continue;
    const fs::path dir = fs::path(r.dir) / fs::path(f->path).parent_path();
    for (const char* png : {"distance_scatter.png", "distance_bins.png", "pr_curve.png"})
      if (fs::exists(dir / png))
        p.emplace_back(m.name + " — " + png, fs::relative(dir / png, fs::absolute(out)).generic_string());
  }
  return p;
}

std::string html_report(const AblationResults& r, const std::vector<Table>& tables, const std::string& out) {
  std::ostringstream os;
  os << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << html_escape(title(r))
     << "</title>\n<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}"
        "th,td{border-top:1px solid #999;border-bottom:1px solid #999;padding:3px 8px;text-align:right}"
        "td:first-child,th:first-child{text-align:left}caption{font-weight:bold;text-align:left}"
        ".note,.src{font-size:85%;color:#444}img{max-width:420px;margin:4px}</style></head><body>\n<h1>"
     << html_escape(title(r)) << "</h1>\n<p>" << html_escape(machine_line(r)) << "</p>\n";
  if (const std::string b = budget_line(r); !b.empty()) os << "<p>" << html_escape(b) << "</p>\n";
  for (const auto& t : tables) os << to_html(t);
  const auto pl = plots(r, out);
  if (!pl.empty()) {
    os << "<h2>Plots</h2>\n";
    for (const auto& [caption, rel] : pl)
      os << "<figure style=\"display:inline-block\"><img src=\"" << html_escape(rel) << "\" alt=\""
         << html_escape(caption) << "\"><figcaption>" << html_escape(caption) << "</figcaption></figure>\n";
  }
  os << "</body></html>\n";
  return os.str();
}

}  // namespace

std::string machine_line(const AblationResults& r) {
  const Json* m = r.manifest.find("machine");
  if (!m || !m->is_object()) return "Machine: not recorded.";
  return "Machine: " + jstr(*m, "cores") + " cores, " + jstr(*m, "uname") + "; LibTorch " + jstr(*m, "libtorch") +
         ", " + jstr(*m, "threads") + " intra-op threads, device " + jstr(*m, "device") + "; run " +
         jstr(*m, "date") + ".";
}

std::string markdown_report(const AblationResults& r, const std::vector<Table>& tables) {
  std::ostringstream os;
  os << "# " << title(r) << "\n\n" << machine_line(r) << "\n\n";
  if (const std::string b = budget_line(r); !b.empty()) os << b << "\n\n";
  for (const auto& t : tables) os << to_markdown(t) << "\n";
  return os.str();
}

std::vector<std::string> write_ablation_report(const std::string& runs_dir, const ReportOptions& o) {
  const AblationResults r = load_ablation_results(runs_dir);
  const auto tables = paper_tables(r);
  const std::string out = o.out.empty() ? (fs::path(runs_dir) / "report").string() : o.out;
  make_dirs(out);
  std::vector<std::string> files;
  auto put = [&](const std::string& name, const std::string& text) {
    const std::string p = (fs::path(out) / name).string();
    write_file_atomic(p, text);
    files.push_back(p);
  };
  for (const auto& f : o.formats) {
    if (f == "md") {
      put("tables.md", markdown_report(r, tables));
    } else if (f == "tex") {
      std::string tex = "% " + title(r) + " -- " + machine_line(r) + "\n% needs \\usepackage{booktabs}\n";
      for (const auto& t : tables) tex += to_latex(t) + "\n";
      put("tables.tex", tex);
    } else if (f == "csv") {
      for (const auto& t : tables) put(t.id + ".csv", to_csv(t));
    }
  }
  put("index.html", html_report(r, tables, out));
  return files;
}

}  // namespace omnidist::report
