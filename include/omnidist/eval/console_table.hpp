#pragma once
// Fixed-width terminal tables in the Ultralytics style: the validation rows
// ("all" and one per class) and the per-epoch training row. A value that was
// not computed (NaN: no distance pairs, an epoch without validation) prints
// as an en dash.
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "omnidist/eval/metrics.hpp"

namespace omnidist::eval {

/// Decimals of the distance errors, the same in every table of the terminal.
constexpr int kAbsErrDecimals = 3;
constexpr int kWErrDecimals = 4;

/// "12.3" with `prec` decimals, or "–" for NaN/inf.
std::string cell(double v, int prec);
/// `eval`'s summary: one row for "all" and one per group: P, R, mAP@.5,
/// mAP@.5:.95, Abs.Err(m), W.Err, CW.Abs(m), matched.
std::string summary_table(const Metrics& all, const std::map<std::string, Metrics>& groups);
/// One row per distance bin: Abs.Err(m), W.Err, CW.Abs(m), matched, labels.
std::string bin_table(const Metrics& m);
/// Header + "all" row + one row per class with ground truth or predictions:
/// Class, Images, Labels, P, R, mAP@.5, mAP@.5:.95, Abs.Err(m), W.Err.
std::string class_table(const Metrics& m);

/// One column of the epoch table: results.csv key, header, width, decimals.
struct EpochColumn {
  std::string key, header;
  int width, prec;
};
/// The epoch table's columns (Epoch, train losses, val loss, P, R, mAP, distance errors, fitness, time).
const std::vector<EpochColumn>& epoch_columns();
std::string epoch_header();
/// `row`: this epoch's results.csv cells; `epoch_text` e.g. "3/50".
std::string epoch_row(const std::vector<std::pair<std::string, double>>& row, const std::string& epoch_text);

}  // namespace omnidist::eval
