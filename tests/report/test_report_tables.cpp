// Table formatting of `omnidist report` on hand-written metrics.json fixtures:
// best in bold, baselines in italics, Δ columns, missing models, CSV sources.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/report/paper_tables.hpp"
#include "omnidist/report/report_writer.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist::report;

namespace {

std::string metrics_json(double w, double a, double p, double r, double m50, double m5095, double bin_far_abs,
                         const std::string& groups = "{}") {
  std::ostringstream os;
  os << "{\"overall\": {\"w_err\": " << w << ", \"abs_err\": " << a << ", \"precision\": " << p
     << ", \"recall\": " << r << ", \"map50\": " << m50 << ", \"map50_95\": " << m5095 << "},"
     << "\"per_bin\": [{\"bin\": \"0-18\", \"lo\": 0, \"hi\": 18, \"w_err\": " << w / 2 << ", \"abs_err\": " << a / 2
     << "}, {\"bin\": \"18-36\", \"lo\": 18, \"hi\": 36, \"w_err\": " << w * 2 << ", \"abs_err\": " << bin_far_abs
     << "}], \"per_class\": [], \"per_group\": " << groups << ", \"settings\": {}}";
  return os.str();
}

std::string group_json(double w, double a, double m50) {
  std::ostringstream os;
  os << "{\"overall\": {\"w_err\": " << w << ", \"abs_err\": " << a << ", \"map50\": " << m50 << "}}";
  return os.str();
}

fs::path make_fixture() {
  const fs::path d = omnidist::test::temp_dir("report_tables");
  using omnidist::test::write_text;
  const std::string groups_d = "{\"steady\": " + group_json(0.05, 0.8, 0.9) + ", \"dynamic\": " +
                               group_json(0.07, 1.2, 0.85) + "}";
  const std::string groups_g = "{\"steady\": " + group_json(0.3, 9.0, 0.9) + ", \"dynamic\": " +
                               group_json(0.5, 12.0, 0.85) + "}";
  write_text(d / "y7-d/metrics.json", metrics_json(0.0612, 0.874, 0.91, 0.88, 0.93, 0.61, 1.5, groups_d));
  write_text(d / "y7-d/shift_1/metrics.json", metrics_json(0.07, 0.9, 0.91, 0.88, 0.93, 0.61, 1.6, groups_d));
  write_text(d / "y7-d/shift_5/metrics.json", metrics_json(0.08, 1.0, 0.90, 0.87, 0.92, 0.60, 2.0, groups_d));
  write_text(d / "y7-d/distance_scatter.png", "png");
  write_text(d / "y7-d/speed.json", "{\"imgsz\": 1024, \"fps\": 3.25, \"median_ms\": 307.7, \"min_ms\": 301.0, "
                                    "\"max_ms\": 320.5, \"iters\": 20, \"device\": \"cpu\", \"threads\": 2, "
                                    "\"precision\": \"int8\"}");
  write_text(d / "y7-wodist/metrics.json", "{\"overall\": {\"w_err\": null, \"abs_err\": null, \"precision\": 0.93, "
                                           "\"recall\": 0.88, \"map50\": 0.94, \"map50_95\": 0.62}, \"per_bin\": [], "
                                           "\"per_group\": {}}");
  write_text(d / "y7-wodist/speed.json", "{\"imgsz\": 1024, \"fps\": 3.5, \"median_ms\": 285.7, \"device\": \"cpu\", "
                                         "\"threads\": 2}");
  write_text(d / "y7-geo/metrics.json", metrics_json(0.41, 10.822, 0.91, 0.88, 0.93, 0.61, 20.0, groups_g));
  write_text(d / "y7-geo/shift_1/metrics.json", metrics_json(0.45, 11.5, 0.91, 0.88, 0.93, 0.61, 22.5, groups_g));
  write_text(d / "y7-geo/shift_5/metrics.json", metrics_json(0.6, 14.0, 0.90, 0.87, 0.92, 0.60, 30.0, groups_g));
  write_text(d / "ablation.json", R"({
    "name": "fixture", "shift_pp": [0, 1, 5], "train_overrides": ["train.epochs=2"],
    "machine": {"cores": 2, "uname": "Linux test", "libtorch": "1.13.0", "threads": 2, "device": "cpu", "date": "x"},
    "models": [
      {"name": "Y7-w/oDist", "folder": "y7-wodist", "kind": "variant", "status": "ok",
       "metrics": {"0": "y7-wodist/metrics.json"}, "speed": "y7-wodist/speed.json"},
      {"name": "Y7-D", "folder": "y7-d", "kind": "variant", "status": "ok", "config": "y7-d/config.yaml",
       "metrics": {"0": "y7-d/metrics.json", "1": "y7-d/shift_1/metrics.json", "5": "y7-d/shift_5/metrics.json"},
       "speed": "y7-d/speed.json"},
      {"name": "Y7-Geo", "folder": "y7-geo", "kind": "baseline", "status": "ok", "boxes_of": "Y7-D",
       "metrics": {"0": "y7-geo/metrics.json", "1": "y7-geo/shift_1/metrics.json", "5": "y7-geo/shift_5/metrics.json"}},
      {"name": "Y7-DA2", "folder": "y7-da2", "kind": "baseline", "status": "not run: no depth model given",
       "boxes_of": "Y7-D", "metrics": {}}
    ]})");
  return d;
}

const Cell& cell(const Table& t, size_t row, size_t col) { return t.rows.at(row).at(col); }

}  // namespace

TEST_CASE("overall table: best in bold, baselines in italics, missing models noted", "[report]") {
  const auto r = load_ablation_results(make_fixture().string());
  const Table t = overall_table(r);
  REQUIRE(t.rows.size() == 4);
  // Abs.Err: Y7-D (row 1) lowest; w/oDist has none.
  CHECK(cell(t, 1, 2).text == "0.874");
  CHECK(cell(t, 1, 2).bold);
  CHECK_FALSE(cell(t, 2, 2).bold);
  CHECK(cell(t, 0, 2).text == "–");
  // mAP@50: w/oDist highest.
  CHECK(cell(t, 0, 5).bold);
  CHECK_FALSE(cell(t, 1, 5).bold);
  // P: w/oDist the one best; R ties (0.880 for all three): bold says "better", so none.
  CHECK(cell(t, 0, 3).bold);
  CHECK_FALSE(cell(t, 1, 3).bold);
  CHECK_FALSE(cell(t, 0, 4).bold);
  CHECK_FALSE(cell(t, 1, 4).bold);
  CHECK_FALSE(cell(t, 2, 4).bold);
  // Baselines italic, variants not.
  CHECK(cell(t, 2, 0).italic);
  CHECK(cell(t, 2, 2).italic);
  CHECK(cell(t, 3, 0).italic);
  CHECK_FALSE(cell(t, 1, 0).italic);
  const std::string md = to_markdown(t);
  CHECK(md.find("| Y7-D | **0.061** | **0.874** |") != std::string::npos);
  CHECK(md.find("| *Y7-Geo* | *0.410* | *10.822* |") != std::string::npos);
  CHECK(md.find("Y7-DA2: not run: no depth model given") != std::string::npos);
  CHECK(md.find("Y7-Geo: distances on the boxes of Y7-D") != std::string::npos);
  CHECK(md.find("y7-d/metrics.json") != std::string::npos);
}

TEST_CASE("a baseline on another model's boxes takes no part in the best box scores", "[report]") {
  // Y7-D alone among the variants: its P/R/mAP are its own best, though Y7-Geo
  // (on Y7-D's boxes) prints the same values.
  const fs::path d = make_fixture();
  std::string manifest = omnidist::read_file((d / "ablation.json").string());
  const std::string wo = R"({"name": "Y7-w/oDist", "folder": "y7-wodist", "kind": "variant", "status": "ok",
       "metrics": {"0": "y7-wodist/metrics.json"}, "speed": "y7-wodist/speed.json"},)";
  const auto at = manifest.find(wo);
  REQUIRE(at != std::string::npos);
  omnidist::test::write_text(d / "ablation.json", manifest.erase(at, wo.size()));
  const Table t = overall_table(load_ablation_results(d.string()));
  REQUIRE(t.rows.size() == 3);
  REQUIRE(cell(t, 0, 0).text == "Y7-D");
  REQUIRE(cell(t, 1, 0).text == "Y7-Geo");
  for (size_t c = 3; c <= 6; ++c) {
    INFO("column " << t.header[c]);
    CHECK(cell(t, 0, c).text == cell(t, 1, c).text);
    CHECK(cell(t, 0, c).bold);
    CHECK_FALSE(cell(t, 1, c).bold);
  }
}

TEST_CASE("shift table: Δ vs 0 px overall and in the farthest bin", "[report]") {
  const auto r = load_ablation_results(make_fixture().string());
  const Table t = shift_table(r);
  // Y7-w/oDist has no shifted evaluation; DA2 not run keeps its row.
  REQUIRE(t.rows.size() == 3);
  REQUIRE(t.header.size() == 1 + 2 + 4 + 4);
  CHECK(t.header[3] == "1 px Abs.Err");
  CHECK(t.header[4] == "1 px Δ");
  CHECK(t.header[5] == "1 px Abs.Err 18-36 m");
  CHECK(cell(t, 0, 0).text == "Y7-D");
  CHECK(cell(t, 0, 1).text == "0.874");
  CHECK(cell(t, 0, 2).text == "1.500");
  CHECK(cell(t, 0, 4).text == "+0.026");
  CHECK(cell(t, 0, 6).text == "+0.100");
  CHECK(cell(t, 0, 8).text == "+0.126");
  CHECK(cell(t, 1, 8).text == "+3.178");
  CHECK(cell(t, 1, 10).text == "+10.000");
  CHECK(cell(t, 0, 7).bold);       // 5 px Abs.Err: Y7-D best
  CHECK_FALSE(cell(t, 0, 8).bold); // Δ columns are not ranked
  CHECK(cell(t, 1, 8).italic);
  bool noted = false;
  for (const auto& n : t.notes) noted = noted || n.find("Y7-w/oDist: not in the shift study") != std::string::npos;
  CHECK(noted);
}

TEST_CASE("bins, condition and speed tables", "[report]") {
  const auto r = load_ablation_results(make_fixture().string());
  const Table b = bins_table(r);
  REQUIRE(b.header.size() == 5);
  CHECK(b.header[1] == "0-18 m W.Err");
  CHECK(cell(b, 1, 2).text == "0.437");
  CHECK(cell(b, 1, 2).bold);
  const Table c = condition_table(r);
  REQUIRE(c.rows.size() == 4);
  CHECK(c.header[1] == "dynamic W.Err");
  CHECK(cell(c, 1, 2).text == "1.200");
  CHECK(cell(c, 1, 2).bold);
  CHECK(cell(c, 2, 5).text == "9.000");
  const Table s = speed_table(r);
  REQUIRE(s.rows.size() == 3);  // Y7-Geo has no speed of its own; DA2 is listed as not run
  CHECK(cell(s, 0, 1).text == "1024×1024");
  CHECK(cell(s, 0, 2).text == "3.50");
  CHECK(cell(s, 0, 2).bold);
  CHECK(cell(s, 2, 2).text == "–");
  CHECK(s.header[4] == "Min–max (ms)");
  CHECK(cell(s, 1, 4).text == "301.0–320.5");  // the spread of the timed runs
  CHECK(cell(s, 1, 5).text == "20");
  CHECK(cell(s, 0, 4).text == "–");            // a speed.json without min/max
  REQUIRE(s.header.back() == "Precision");
  CHECK(cell(s, 1, 8).text == "int8");
  CHECK(cell(s, 0, 8).text == "–");  // a speed.json without it
}

TEST_CASE("LaTeX, CSV and HTML renderings", "[report]") {
  const fs::path d = make_fixture();
  const auto r = load_ablation_results(d.string());
  const Table t = overall_table(r);
  const std::string tex = to_latex(t);
  CHECK(tex.find("\\toprule") != std::string::npos);
  CHECK(tex.find("\\midrule") != std::string::npos);
  CHECK(tex.find("\\bottomrule") != std::string::npos);
  CHECK(tex.find("Y7-D & \\textbf{0.061} & \\textbf{0.874}") != std::string::npos);
  CHECK(tex.find("\\textit{Y7-Geo}") != std::string::npos);
  CHECK(tex.find("mAP@50:95") != std::string::npos);
  const std::string csv = to_csv(t);
  CHECK(csv.find("Model,W.Err,Abs.Err (m),P,R,mAP@50,mAP@50:95,Matched,source\n") == 0);
  CHECK(csv.find("Y7-D,0.0612,0.874,0.91,0.88,0.93,0.61,,y7-d/metrics.json (config y7-d/config.yaml)\n") !=
        std::string::npos);
  CHECK(csv.find("Y7-DA2,,,,,,,,\n") != std::string::npos);

  ReportOptions o;
  o.formats = parse_formats("md,tex,csv");
  const auto files = write_ablation_report(d.string(), o);
  CHECK(files.size() == 1 + 1 + 5 + 1);
  std::ifstream in(d / "report" / "index.html");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string html = ss.str();
  CHECK(html.find("<b>0.874</b>") != std::string::npos);
  CHECK(html.find("<i>Y7-Geo</i>") != std::string::npos);
  // Images are embedded (the page works when copied alone) and link their file.
  CHECK(html.find("src=\"data:image/png;base64,cG5n\"") != std::string::npos);  // base64("png")
  CHECK(html.find("href=\"../y7-d/distance_scatter.png\"") != std::string::npos);
  CHECK(html.find("href=\"../y7-d/metrics.json\"") != std::string::npos);  // each row's source file
  CHECK(html.find("src=\"../") == std::string::npos);
  CHECK(html.find("http") == std::string::npos);  // offline: no remote assets
  CHECK(html.find("LibTorch 1.13.0") != std::string::npos);
  CHECK_THROWS(parse_formats("md,pdf"));
}

TEST_CASE("missing manifest or metrics file is an error naming the file", "[report]") {
  const fs::path d = omnidist::test::temp_dir("report_missing");
  CHECK_THROWS_WITH(load_ablation_results(d.string()), Catch::Contains("ablation.json"));
  omnidist::test::write_text(d / "ablation.json",
                             R"({"models": [{"name": "A", "metrics": {"0": "a/metrics.json"}}]})");
  CHECK_THROWS_WITH(load_ablation_results(d.string()), Catch::Contains("a/metrics.json"));
}

TEST_CASE("a metric of the wrong type is an error naming the file and the key, not a dash", "[report]") {
  const fs::path d = make_fixture();
  const std::string good = omnidist::read_file((d / "y7-d/metrics.json").string());
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    REQUIRE(at != std::string::npos);
    omnidist::test::write_text(d / "y7-d/metrics.json", s.replace(at, from.size(), to));
  };
  with("\"abs_err\": 0.874", "\"abs_err\": \"0.874\"");
  CHECK_THROWS_WITH(load_ablation_results(d.string()),
                    Catch::Contains("y7-d/metrics.json") && Catch::Contains("'overall.abs_err' must be a number, got \"0.874\""));
  with("\"abs_err\": 1.5", "\"abs_err\": [1.5]");
  CHECK_THROWS_WITH(load_ablation_results(d.string()), Catch::Contains("'per_bin[1].abs_err' must be a number"));
  with("\"map50\": 0.9}", "\"map50\": true}");
  CHECK_THROWS_WITH(load_ablation_results(d.string()), Catch::Contains("'per_group.dynamic.overall.map50' must be a number") ||
                                                        Catch::Contains("'per_group.steady.overall.map50' must be a number"));
  with("\"abs_err\": 0.874", "\"abs_err\": null");  // null is how NaN is written
  CHECK_NOTHROW(load_ablation_results(d.string()));
  omnidist::test::write_text(d / "y7-d/metrics.json", good);
  omnidist::test::write_text(d / "y7-d/speed.json", "{\"imgsz\": 1024, \"fps\": \"fast\"}");
  CHECK_THROWS_WITH(load_ablation_results(d.string()),
                    Catch::Contains("y7-d/speed.json") && Catch::Contains("'fps' must be a number, got \"fast\""));
}

TEST_CASE("tables.tex: math-mode symbols, table* for wide tables, en dashes, backticks", "[report]") {
  Table t{"wide", "Errors for d > 5 m and d < 2 m", {"Model", "a", "b", "c", "d", "e", "f"}};
  t.add_row({Cell::label("Y7-D"), Cell::label("0-7.2"), Cell::number(-0.5, 1), Cell::number(1, 1),
             Cell::number(2, 1), Cell::number(3, 1), Cell::number(4, 1)},
            "y7-d/metrics.json");
  t.notes.push_back("trained with `train.epochs=2`");
  const std::string tex = to_latex(t);
  CHECK(tex.find("\\begin{table*}") != std::string::npos);
  CHECK(tex.find("\\end{table*}") != std::string::npos);
  CHECK(tex.find("d $>$ 5 m and d $<$ 2 m") != std::string::npos);
  CHECK(tex.find("0--7.2") != std::string::npos);
  CHECK(tex.find("-0.5") != std::string::npos);  // a minus sign is not a range
  CHECK(tex.find("\\texttt{train.epochs=2}") != std::string::npos);
  Table narrow{"n", "N", {"Model", "x"}};
  narrow.add_row({Cell::label("A"), Cell::number(1, 1)});
  CHECK(to_latex(narrow).find("\\begin{table}[t]") != std::string::npos);
}

TEST_CASE("tables.tex of a report compiles with pdflatex and booktabs", "[report][latex]") {
  if (std::system("pdflatex --version > /dev/null 2>&1") != 0) {
    OD_SKIP_MISSING("pdflatex (apt-get install texlive-latex-base texlive-latex-recommended)");
  }
  const fs::path d = make_fixture();
  ReportOptions o;
  o.formats = parse_formats("tex");
  write_ablation_report(d.string(), o);
  const fs::path rep = d / "report";
  omnidist::test::write_text(rep / "doc.tex",
             "\\documentclass[twocolumn]{article}\n\\usepackage[T1]{fontenc}\n\\usepackage{booktabs}\n"
             "\\begin{document}\n\\input{tables.tex}\n\\end{document}\n");
  const std::string cmd = "cd '" + rep.string() +
                          "' && pdflatex -interaction=nonstopmode -halt-on-error doc.tex > pdflatex.out 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log(rep / "pdflatex.out");
  std::stringstream ls;
  ls << log.rdbuf();
  INFO(ls.str());
  CHECK(rc == 0);
  CHECK(fs::exists(rep / "doc.pdf"));
  CHECK(ls.str().find("Missing character") == std::string::npos);
}

TEST_CASE("intervals table: the head's scores and its constant-width baseline's", "[report]") {
  const fs::path d = make_fixture();
  // Y7-D's metrics with a distance_interval object, as eval writes it.
  std::string m = metrics_json(0.0612, 0.874, 0.91, 0.88, 0.93, 0.61, 1.5);
  m.insert(m.size() - 1, R"(, "distance_interval": {"n": 40, "level": 0.9, "nll": 1.25, "nll_constant": 1.5,
    "at_levels": [{"level": 0.5, "coverage": 0.5, "constant_coverage": 0.45},
                  {"level": 0.8, "coverage": 0.8, "constant_coverage": 0.75},
                  {"level": 0.9, "coverage": 0.925, "width": 2.5, "interval_score": 3.25,
                   "constant_coverage": 0.95, "constant_width": 3.0, "constant_interval_score": 3.75},
                  {"level": 0.95, "coverage": null, "constant_coverage": 0.975}]})");
  omnidist::test::write_text(d / "y7-d/metrics.json", m);
  const Table t = intervals_table(load_ablation_results(d.string()));
  REQUIRE(t.rows.size() == 2);  // only Y7-D has intervals
  CHECK(t.header[5] == "Cov. 90%");
  CHECK(cell(t, 0, 0).text == "Y7-D");
  CHECK(cell(t, 0, 1).text == "40");
  CHECK(cell(t, 0, 2).text == "1.250");
  CHECK(cell(t, 0, 5).text == "0.925");
  CHECK(cell(t, 0, 6).text == "–");  // null: not computed
  CHECK(cell(t, 0, 7).text == "2.500");
  CHECK(cell(t, 0, 8).text == "3.250");
  CHECK(cell(t, 1, 0).text == "Y7-D (constant width)");
  CHECK(cell(t, 1, 2).text == "1.500");
  CHECK(cell(t, 1, 3).text == "0.450");
  CHECK(cell(t, 1, 5).text == "0.950");
  CHECK(cell(t, 1, 8).text == "3.750");
  CHECK(intervals_table(load_ablation_results(make_fixture().string())).empty());  // nobody has intervals
  // A calibration per predicted-distance bin is named in the head's row.
  m.insert(m.find("\"at_levels\""), R"("calibration_groups": [0, 4, 8, 12], )");
  omnidist::test::write_text(d / "y7-d/metrics.json", m);
  const Table g = intervals_table(load_ablation_results(d.string()));
  REQUIRE(g.rows.size() == 2);
  CHECK(cell(g, 0, 0).text == "Y7-D (per-bin calibration)");
  CHECK(cell(g, 1, 0).text == "Y7-D (constant width)");
}
