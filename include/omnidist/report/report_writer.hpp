#pragma once
// `omnidist report RUNS_DIR`: the paper's tables of an ablation folder as
// Markdown (tables.md), LaTeX with booktabs (tables.tex), one CSV per table
// (<id>.csv, with a source column naming the metrics file of every row) and
// an index.html with the tables and the evaluation plots (relative links, no
// scripts or remote assets: viewable offline). Every format starts with the
// machine the ablation ran on (cores, uname, LibTorch, threads).
//
//   ReportOptions o; o.formats = {"md", "csv"};
//   auto files = write_ablation_report("runs/ablation-synth-loaf", o);
#include <string>
#include <vector>

#include "omnidist/report/results.hpp"
#include "omnidist/report/table.hpp"

namespace omnidist::report {

struct ReportOptions {
  std::vector<std::string> formats{"md", "tex", "csv"};  ///< md | tex | csv (index.html is always written)
  std::string out;  ///< "" = <runs_dir>/report
};

/// "md,tex" → {"md", "tex"}; Error naming an unknown format ("html" is accepted and implied).
std::vector<std::string> parse_formats(const std::string& list);
/// One paragraph about the machine, from the manifest's `machine` object.
std::string machine_line(const AblationResults& r);
/// Writes the files (atomically) and returns their paths.
std::vector<std::string> write_ablation_report(const std::string& runs_dir, const ReportOptions& o);
/// The Markdown document alone (title, machine, tables), e.g. for docs.
std::string markdown_report(const AblationResults& r, const std::vector<Table>& tables);

}  // namespace omnidist::report
