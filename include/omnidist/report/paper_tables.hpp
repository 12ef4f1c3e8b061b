#pragma once
// The paper's tables from an ablation's results (report/results.hpp):
//   overall    W.Err, Abs.Err, P, R, mAP@50, mAP@50:95 per model
//   bins       W.Err and Abs.Err per distance bin per model
//   shift      Abs.Err overall and in the farthest bin per principal-point shift, with Δ vs 0 px
//   condition  W.Err, Abs.Err, mAP@50 per motion condition (steady / dynamic)
//   speed      inference FPS per model, with device and threads
// Baselines are in italics and the best value of every column in bold
// (lowest error, highest P/R/mAP/FPS). A model without numbers keeps its row
// with "–" and a note saying why (e.g. "not run: no depth model given").
#include <vector>

#include "omnidist/report/results.hpp"
#include "omnidist/report/table.hpp"

namespace omnidist::report {

Table overall_table(const AblationResults& r);
Table bins_table(const AblationResults& r);
/// Empty table (no rows) when no model has a shifted evaluation.
Table shift_table(const AblationResults& r);
/// Empty table when the metrics have no groups (dataset without conditions).
Table condition_table(const AblationResults& r);
Table speed_table(const AblationResults& r);
/// Calibrated distance intervals (metrics.json `distance_interval`): a row per
/// model that has them and one for its constant-width baseline.
Table intervals_table(const AblationResults& r);
/// All of the above, empty ones left out.
std::vector<Table> paper_tables(const AblationResults& r);

}  // namespace omnidist::report
