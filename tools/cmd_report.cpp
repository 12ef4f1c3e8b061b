// `omnidist report`; its usage text (kUsage, below) is what `omnidist report --help` prints.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/report/report_writer.hpp"

namespace {

int run_report(omnidist::cli::Args& a) {
  using namespace omnidist;
  report::ReportOptions o;
  if (auto f = a.opt("format")) o.formats = report::parse_formats(*f);
  o.out = a.get("out");
  a.finish();
  if (a.positionals().size() != 1) throw Error("report: give exactly one RUNS_DIR (e.g. runs/ablation-synth-loaf)");
  if (!a.user_overrides().empty()) throw Error("report: takes no key=value overrides");
  for (const auto& f : report::write_ablation_report(a.positionals()[0], o)) std::printf("%s\n", f.c_str());
  return 0;
}

const char* const kUsage = R"(omnidist report RUNS_DIR [--format md,tex,csv] [--out DIR]
The paper's tables of an ablation folder (written by `omnidist ablate`) as
Markdown, LaTeX and CSV, plus index.html with the tables and plots.
)";
}  // namespace

OD_COMMAND(report, "tables (md, tex, csv) and index.html of an ablation folder", kUsage, run_report);
