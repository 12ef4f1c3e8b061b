#pragma once
// A small table model for the paper's tables and its renderers: Markdown,
// LaTeX (booktabs), CSV and HTML. Cells keep their numeric value next to the
// formatted text, so "best in bold" is decided on numbers and the CSV carries
// full precision. Every row names the file its numbers came from (`source`),
// which the CSV writes as a column and the other formats as footnotes.
//
//   Table t{"overall", "Overall", {"Model", "Abs.Err (m)"}};
//   t.add_row({Cell::text("Y7-D"), Cell::number(0.874, 3)}, "y7-d/metrics.json");
//   mark_best(t, 1, /*lower_is_better=*/true);
//   std::string md = to_markdown(t);
#include <cmath>
#include <string>
#include <vector>

namespace omnidist::report {

struct Cell {
  std::string text;
  double value = NAN;  ///< NaN for text cells and missing numbers
  int precision = 3;   ///< decimals of `text` (CSV writes full precision)
  bool bold = false, italic = false;

  static Cell label(const std::string& s, bool italic = false);
  /// Formatted with `precision` decimals; NaN → "–". `signed_` writes "+0.123".
  static Cell number(double v, int precision = 3, bool signed_ = false);
  static Cell missing(const std::string& why = "–");
  bool has_value() const { return std::isfinite(value); }
};

struct Table {
  std::string id;     ///< file stem: overall → overall.csv
  std::string title;  ///< caption
  std::vector<std::string> header;
  std::vector<std::vector<Cell>> rows;
  std::vector<std::string> sources;  ///< per row: metrics file(s) the numbers came from
  std::vector<std::string> notes;    ///< printed under the table

  Table() = default;
  Table(std::string id_, std::string title_, std::vector<std::string> header_)
      : id(std::move(id_)), title(std::move(title_)), header(std::move(header_)) {}
  /// Throws when the row's width differs from the header's.
  void add_row(std::vector<Cell> cells, const std::string& source = "");
  bool empty() const { return rows.empty(); }
};

/// Bold the best numeric cell of column `col` when one row alone holds it (a
/// tie bolds nothing: bold says "this one is better"). Cells without a value,
/// and rows `i` with `competes[i] == false` (when given), take no part.
void mark_best(Table& t, size_t col, bool lower_is_better, const std::vector<bool>& competes = {});
/// Italicise every cell of row `row` (the paper's baselines).
void italicize_row(Table& t, size_t row);

std::string to_markdown(const Table& t);
/// booktabs tabular inside a table environment with a caption and label tab:<id>.
std::string to_latex(const Table& t);
/// Header + a `source` column; numbers with full precision, emphasis dropped.
std::string to_csv(const Table& t);
/// A <table> with a <caption>; emphasis as <b>/<i>, notes and sources below.
/// `link_base` (non-empty): source files become links, `link_base` + path
/// (e.g. "../" from a report folder inside the ablation folder).
std::string to_html(const Table& t, const std::string& link_base = "");

std::string latex_escape(const std::string& s);
std::string html_escape(const std::string& s);
std::string csv_field(const std::string& s);

}  // namespace omnidist::report
