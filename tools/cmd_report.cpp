// `omnidist report`; `omnidist report --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/report/report_writer.hpp"

namespace {

int run_report(omnidist::cli::Args& a) {
  using namespace omnidist;
  report::ReportOptions o;
  std::optional<std::string> formats;
  a.option("--format", formats, "comma list of md, tex, csv (index.html is always written)");
  a.option("--out", o.out, "output folder (default: RUNS_DIR/report)");
  a.operands("RUNS_DIR", "the ablation folder (written by omnidist ablate)");
  a.parse();
  if (formats) o.formats = report::parse_formats(*formats);
  if (a.positionals().size() != 1) throw Error("report: give exactly one RUNS_DIR (e.g. runs/ablation-synth-loaf)");
  if (!a.user_overrides().empty()) throw Error("report: takes no key=value overrides");
  for (const auto& f : report::write_ablation_report(a.positionals()[0], o)) std::printf("%s\n", f.c_str());
  return 0;
}

const char* const kMore = R"(
The paper's tables of an ablation folder (written by `omnidist ablate`) as
Markdown, LaTeX and CSV, plus index.html with the tables and plots.
)";
}  // namespace

OD_COMMAND(report, "tables (md, tex, csv) and index.html of an ablation folder", kMore, run_report);
