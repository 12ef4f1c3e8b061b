#include "omnidist/report/report_writer.hpp"

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/report/paper_tables.hpp"

namespace omnidist::report {

namespace fs = std::filesystem;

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
  const Json* v = json_find(j, k);
  if (!v) return "?";
  if (v->is_string()) return v->get<std::string>();
  if (v->is_number()) return shift_key(v->get<double>());
  return dump_json(*v);
}

std::string title(const AblationResults& r) {
  const Json* n = json_find(r.manifest, "name");
  return "Ablation " + (n && n->is_string() ? n->get<std::string>() : fs::path(r.dir).filename().string());
}

std::string budget_line(const AblationResults& r) {
  const Json* b = json_find(r.manifest, "train_overrides");
  if (!b || !b->is_array() || !b->size()) return "";
  std::string s = "Training overrides of every variant:";
  for (const auto& v : *b) s += " `" + v.get<std::string>() + "`";
  return s;
}

// Base64 (RFC 4648) for data: URIs, so index.html carries its images.
std::string base64(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8 | uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += k[(v >> s) & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = uint32_t(uint8_t(in[i])) << 16 | uint32_t(uint8_t(in[i + 1])) << 8;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string data_uri(const fs::path& file) {
  const std::string ext = file.extension().string();
  const std::string mime = ext == ".png" ? "image/png" : "image/jpeg";
  return "data:" + mime + ";base64," + base64(read_file(file.string()));
}

// Markdown `code` in notes → <code>, the rest escaped.
std::string html_text(const std::string& s) {
  std::string out;
  bool code = false;
  size_t start = 0;
  for (size_t i = 0; i <= s.size(); ++i)
    if (i == s.size() || s[i] == '`') {
      const std::string part = html_escape(s.substr(start, i - start));
      out += code ? "<code>" + part + "</code>" : part;
      code = !code;
      start = i + 1;
    }
  return out;
}

struct Figure {
  std::string caption, file;  // file: absolute or relative to the cwd
};

// Per model: training curves and val predictions from its run folder, the
// evaluation plots of its unshifted metrics file.
std::vector<std::pair<std::string, std::vector<Figure>>> figures(const AblationResults& r) {
  std::vector<std::pair<std::string, std::vector<Figure>>> out;
  for (const auto& m : r.models) {
    std::vector<Figure> f;
    const fs::path run = fs::path(r.dir) / m.folder;
    auto add = [&](const fs::path& dir, const char* name, const char* caption) {
      if (!m.folder.empty() && fs::exists(dir / name)) f.push_back({caption, (dir / name).string()});
    };
    add(run, "results.png", "training curves");
    add(run, "val_batch0_labels.jpg", "validation batch: ground truth");
    add(run, "val_batch0_pred.jpg", "validation batch: predictions");
    if (const MetricsFile* mf = m.at_shift(0)) {
      const fs::path dir = fs::path(r.dir) / fs::path(mf->path).parent_path();
      for (auto [png, cap] : std::initializer_list<std::pair<const char*, const char*>>{
               {"distance_scatter.png", "predicted vs true distance"},
               {"distance_error_hist.png", "distance error"},
               {"distance_bins.png", "error per distance bin"},
               {"pr_curve.png", "precision-recall"},
               {"confusion_matrix.png", "confusion matrix"},
               {"reliability.png", "distance interval coverage"}})
        if (fs::exists(dir / png)) f.push_back({cap, (dir / png).string()});
    }
    if (!f.empty()) out.emplace_back(m.name, std::move(f));
  }
  return out;
}

std::string html_report(const AblationResults& r, const std::vector<Table>& tables, const std::string& out) {
  std::ostringstream os;
  os << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>"
     << html_escape(title(r)) << "</title>\n<style>\n"
        "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;font-size:16px;line-height:1.45;"
        "color:#222;max-width:1280px;margin:0 auto;padding:1.5em 2em}\n"
        "h1{font-size:1.8em;margin-bottom:.2em}h2{margin-top:1.8em;border-bottom:1px solid #ddd;padding-bottom:.2em}\n"
        "table{border-collapse:collapse;margin:1.2em 0 .4em;font-variant-numeric:tabular-nums}\n"
        "th,td{padding:4px 12px;text-align:right}th{border-bottom:1px solid #444}\n"
        "tr:first-of-type th{border-top:2px solid #444}tr:last-child td{border-bottom:2px solid #444}\n"
        "tr:nth-child(odd) td{background:#f6f8fa}td:first-child,th:first-child{text-align:left}\n"
        "caption{font-weight:600;text-align:left;padding-bottom:.3em}\n"
        ".note,.src,.meta{font-size:90%;color:#555}.src{word-break:break-all}\n"
        "code{background:#f0f0f0;padding:1px 4px;border-radius:3px}\n"
        ".grid{display:grid;grid-template-columns:repeat(auto-fill,minmax(380px,1fr));gap:16px}\n"
        "figure{margin:0;border:1px solid #e3e3e3;border-radius:6px;padding:8px;background:#fff}\n"
        "figure img{width:100%;height:auto;cursor:zoom-in;display:block}\n"
        "figure.wide{grid-column:1/-1}\n"
        "figcaption{font-size:90%;color:#444;margin-top:4px}\n"
        "#lightbox{display:none;position:fixed;inset:0;background:rgba(0,0,0,.85);z-index:10;cursor:zoom-out;"
        "align-items:center;justify-content:center}\n"
        "#lightbox img{max-width:96vw;max-height:94vh;background:#fff}\n"
        "</style></head><body>\n<h1>"
     << html_escape(title(r)) << "</h1>\n<p class=\"meta\">" << html_escape(machine_line(r)) << "</p>\n";
  if (const std::string b = budget_line(r); !b.empty()) os << "<p class=\"meta\">" << html_text(b) << "</p>\n";
  os << "<p class=\"meta\">Data: <a href=\""
     << html_escape(fs::relative(fs::absolute(fs::path(r.dir) / "ablation.json"), fs::absolute(out)).generic_string())
     << "\">ablation.json</a>. The tables below link the metrics file behind each row.</p>\n";
  std::string base = fs::relative(fs::absolute(r.dir), fs::absolute(out)).generic_string();
  base = base.empty() || base == "." ? "" : base + "/";
  for (const auto& t : tables) os << "<section>\n" << to_html(t, base.empty() ? "./" : base) << "</section>\n";
  for (const auto& [model, figs] : figures(r)) {
    os << "<h2>" << html_escape(model) << "</h2>\n<div class=\"grid\">\n";
    for (const auto& f : figs) {
      const std::string rel = fs::relative(fs::absolute(f.file), fs::absolute(out)).generic_string();
      // The training curves are a 4x2 grid of panels: give them the whole row.
      os << (fs::path(f.file).filename() == "results.png" ? "<figure class=\"wide\">" : "<figure>") << "<img src=\"" << data_uri(f.file) << "\" alt=\"" << html_escape(model + ": " + f.caption)
         << "\" onclick=\"zoom(this)\"><figcaption>" << html_escape(f.caption) << " &middot; <a href=\""
         << html_escape(rel) << "\">" << html_escape(fs::path(f.file).filename().string()) << "</a></figcaption></figure>\n";
    }
    os << "</div>\n";
  }
  os << "<div id=\"lightbox\" onclick=\"this.style.display='none'\"><img alt=\"enlarged figure\"></div>\n"
        "<script>function zoom(i){var b=document.getElementById('lightbox');b.firstChild.src=i.src;"
        "b.style.display='flex';}document.addEventListener('keydown',function(e){if(e.key==='Escape')"
        "document.getElementById('lightbox').style.display='none';});</script>\n";
  os << "</body></html>\n";
  return os.str();
}

}  // namespace

std::string machine_line(const AblationResults& r) {
  const Json* m = json_find(r.manifest, "machine");
  if (!m || !m->is_object()) return "Machine: not recorded.";
  const std::string cpu = m->contains("cpu") ? jstr(*m, "cpu") + " (" + jstr(*m, "isa") + "), " : "";
  return "Machine: " + cpu + jstr(*m, "cores") + " cores, " + jstr(*m, "uname") + "; LibTorch " + jstr(*m, "libtorch") +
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
