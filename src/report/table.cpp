#include "omnidist/report/table.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <sstream>

#include "omnidist/core/error.hpp"

namespace omnidist::report {

Cell Cell::label(const std::string& s, bool italic) {
  Cell c;
  c.text = s;
  c.italic = italic;
  return c;
}

Cell Cell::number(double v, int precision, bool signed_) {
  Cell c;
  c.precision = precision;
  if (!std::isfinite(v)) {
    c.text = "–";
    return c;
  }
  c.value = v;
  c.text = signed_ ? fmt::format("{:+.{}f}", v, precision) : fmt::format("{:.{}f}", v, precision);
  return c;
}

Cell Cell::missing(const std::string& why) { return label(why); }

void Table::add_row(std::vector<Cell> cells, const std::string& source) {
  OD_CHECK(cells.size() == header.size(), "table '", id, "': row of ", cells.size(), " cells for ", header.size(),
           " columns");
  rows.push_back(std::move(cells));
  sources.push_back(source);
}

void mark_best(Table& t, size_t col, bool lower_is_better, const std::vector<bool>& competes) {
  auto in = [&](size_t i) {
    const auto& r = t.rows[i];
    return col < r.size() && r[col].has_value() && (competes.empty() || (i < competes.size() && competes[i]));
  };
  double best = NAN;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    if (!in(i)) continue;
    // Compare the printed values: two cells that print alike are tied.
    const double v = std::stod(t.rows[i][col].text);
    if (!std::isfinite(best) || (lower_is_better ? v < best : v > best)) best = v;
  }
  if (!std::isfinite(best)) return;
  std::vector<size_t> at;
  for (size_t i = 0; i < t.rows.size(); ++i)
    if (in(i) && std::stod(t.rows[i][col].text) == best) at.push_back(i);
  if (at.size() == 1) t.rows[at[0]][col].bold = true;
}

void italicize_row(Table& t, size_t row) {
  for (auto& c : t.rows.at(row)) c.italic = true;
}

namespace {

std::string md_cell(const Cell& c) {
  if (c.text.empty()) return "";
  std::string s;
  for (char ch : c.text) s += ch == '|' ? std::string("\\|") : std::string(1, ch);
  if (c.bold && c.italic) return "***" + s + "***";
  if (c.bold) return "**" + s + "**";
  if (c.italic) return "*" + s + "*";
  return s;
}

std::string numbered_sources(const Table& t, const std::string& prefix, const std::string& sep,
                             std::string (*esc)(const std::string&)) {
  std::string out;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    if (t.sources[i].empty()) continue;
    out += prefix + esc(t.rows[i][0].text) + ": " + esc(t.sources[i]) + sep;
  }
  return out;
}

std::string identity(const std::string& s) { return s; }

}  // namespace

std::string to_markdown(const Table& t) {
  std::ostringstream os;
  os << "**" << t.title << "**\n\n|";
  for (const auto& h : t.header) os << " " << h << " |";
  os << "\n|";
  for (size_t i = 0; i < t.header.size(); ++i) os << (i == 0 ? ":---|" : "---:|");
  os << "\n";
  for (const auto& r : t.rows) {
    os << "|";
    for (const auto& c : r) os << " " << md_cell(c) << " |";
    os << "\n";
  }
  if (!t.notes.empty()) {
    os << "\n";
    for (const auto& n : t.notes) os << "- " << n << "\n";
  }
  const std::string src = numbered_sources(t, "", "; ", identity);
  if (!src.empty()) os << "\n<sub>Sources — " << src.substr(0, src.size() - 2) << "</sub>\n";
  return os.str();
}

std::string latex_escape(const std::string& s_in) {
  // `code` (Markdown in notes and budget lines) becomes \texttt{code}; the
  // text between backticks is escaped like the rest.
  if (s_in.find('`') != std::string::npos) {
    std::string out;
    bool code = false;
    size_t start = 0;
    for (size_t i = 0; i <= s_in.size(); ++i)
      if (i == s_in.size() || s_in[i] == '`') {
        const std::string part = latex_escape(s_in.substr(start, i - start));
        out += code ? "\\texttt{" + part + "}" : part;
        code = !code;
        start = i + 1;
      }
    return out;
  }
  // Numeric ranges ("0-7.2", "5-10") take an en dash, as in print.
  std::string s;
  for (size_t i = 0; i < s_in.size(); ++i) {
    const bool range = s_in[i] == '-' && i > 0 && i + 1 < s_in.size() && std::isdigit((unsigned char)s_in[i - 1]) &&
                       std::isdigit((unsigned char)s_in[i + 1]);
    s += range ? std::string("--") : std::string(1, s_in[i]);
  }
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "$<$"; break;  // text mode would print ¡ and ¿ with OT1 fonts
      case '>': o += "$>$"; break;
      case '_': case '%': case '&': case '#': case '$': case '{': case '}': o += '\\'; o += c; break;
      case '~': o += "\\textasciitilde{}"; break;
      case '^': o += "\\textasciicircum{}"; break;
      case '\\': o += "\\textbackslash{}"; break;
      default: o += c;
    }
  }
  // UTF-8 signs the tables use.
  std::string r;
  for (size_t i = 0; i < o.size();) {
    if (o.compare(i, 3, "–") == 0) { r += "--"; i += 3; }
    else if (o.compare(i, 2, "Δ") == 0) { r += "$\\Delta$"; i += 2; }
    else if (o.compare(i, 2, "×") == 0) { r += "$\\times$"; i += 2; }
    else if (o.compare(i, 2, "Σ") == 0) { r += "$\\Sigma$"; i += 2; }
    else if (o.compare(i, 2, "·") == 0) { r += "$\\cdot$"; i += 2; }
    else if (o.compare(i, 3, "−") == 0) { r += "-"; i += 3; }
    else if (o.compare(i, 3, "d̂") == 0) { r += "$\\hat{d}$"; i += 3; }
    else if (o.compare(i, 3, "≤") == 0) { r += "$\\le$"; i += 3; }
    else if (o.compare(i, 3, "≥") == 0) { r += "$\\ge$"; i += 3; }
    else if (o.compare(i, 2, "±") == 0) { r += "$\\pm$"; i += 2; }
    else if (o.compare(i, 2, "°") == 0) { r += "$^\\circ$"; i += 2; }
    else if (o.compare(i, 3, "—") == 0) { r += "---"; i += 3; }
    else if (o[i] == '|') { r += "$|$"; ++i; }
    else r += o[i++];
  }
  return r;
}

std::string to_latex(const Table& t) {
  std::ostringstream os;
  // Wide tables span both columns of a two-column paper (table*) and shrink a little.
  const bool wide = t.header.size() > 6;
  const std::string env = wide ? "table*" : "table";
  os << "\\begin{" << env << "}[t]\n\\centering\n" << (wide ? "\\small\n" : "") << "\\caption{"
     << latex_escape(t.title) << "}\n\\label{tab:" << t.id
     << "}\n\\begin{tabular}{l" << std::string(t.header.size() - 1, 'r') << "}\n\\toprule\n";
  for (size_t i = 0; i < t.header.size(); ++i) os << (i ? " & " : "") << latex_escape(t.header[i]);
  os << " \\\\\n\\midrule\n";
  for (const auto& r : t.rows) {
    for (size_t i = 0; i < r.size(); ++i) {
      std::string s = latex_escape(r[i].text);
      if (r[i].bold) s = "\\textbf{" + s + "}";
      if (r[i].italic) s = "\\textit{" + s + "}";
      os << (i ? " & " : "") << s;
    }
    os << " \\\\\n";
  }
  os << "\\bottomrule\n\\end{tabular}\n";
  for (const auto& n : t.notes) os << "\\par{\\footnotesize " << latex_escape(n) << "}\n";
  os << "\\end{" << env << "}\n";
  const std::string src = numbered_sources(t, "% source ", "\n", identity);
  return os.str() + src;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string to_csv(const Table& t) {
  std::ostringstream os;
  for (const auto& h : t.header) os << csv_field(h) << ",";
  os << "source\n";
  for (size_t i = 0; i < t.rows.size(); ++i) {
    for (const auto& c : t.rows[i]) {
      if (c.has_value()) {
        os << fmt::format("{:.9g}", c.value) << ",";
      } else {
        os << csv_field(c.text == "–" ? "" : c.text) << ",";
      }
    }
    os << csv_field(t.sources[i]) << "\n";
  }
  return os.str();
}

std::string html_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string to_html(const Table& t, const std::string& link_base) {
  std::ostringstream os;
  os << "<table id=\"" << html_escape(t.id) << "\">\n<caption>" << html_escape(t.title) << "</caption>\n<tr>";
  for (const auto& h : t.header) os << "<th>" << html_escape(h) << "</th>";
  os << "</tr>\n";
  for (const auto& r : t.rows) {
    os << "<tr>";
    for (const auto& c : r) {
      std::string s = html_escape(c.text);
      if (c.bold) s = "<b>" + s + "</b>";
      if (c.italic) s = "<i>" + s + "</i>";
      os << "<td>" << s << "</td>";
    }
    os << "</tr>\n";
  }
  os << "</table>\n";
  for (const auto& n : t.notes) os << "<p class=\"note\">" << html_escape(n) << "</p>\n";
  std::string src = numbered_sources(t, "", "<br>", html_escape);
  if (!link_base.empty()) {  // words naming files (metrics.json, config.yaml) become links
    src.clear();
    for (size_t i = 0; i < t.rows.size(); ++i) {
      if (t.sources[i].empty()) continue;
      std::istringstream words(t.sources[i]);
      std::string line = html_escape(t.rows[i][0].text) + ":";
      for (std::string w; words >> w;) {
        std::string tail;  // "(config y7-d/config.yaml)": keep the bracket out of the link
        while (!w.empty() && (w.back() == ')' || w.back() == ',' || w.back() == ';')) tail.insert(0, 1, w.back()), w.pop_back();
        const bool file = w.find('/') != std::string::npos && w.find('.') != std::string::npos && w[0] != '(';
        line += " " + (file ? "<a href=\"" + html_escape(link_base + w) + "\">" + html_escape(w) + "</a>"
                            : html_escape(w)) + html_escape(tail);
      }
      src += line + "<br>";
    }
  }
  if (!src.empty()) os << "<p class=\"src\">Sources:<br>" << src << "</p>\n";
  return os.str();
}

}  // namespace omnidist::report
