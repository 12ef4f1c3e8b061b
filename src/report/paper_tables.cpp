#include "omnidist/report/paper_tables.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace omnidist::report {

namespace {

Cell name_cell(const ModelResult& m) { return Cell::label(m.name, m.baseline()); }

// `detection_cols`: columns of box scores (P, R, mAP, matched). A baseline
// that scores another model's boxes repeats that model's values there, so it
// takes no part in their best.
void finish(Table& t, const AblationResults& r, const std::vector<const ModelResult*>& rows,
            const std::vector<std::pair<size_t, bool>>& best_cols, const std::set<size_t>& detection_cols = {}) {
  for (size_t i = 0; i < rows.size(); ++i)
    if (rows[i]->baseline()) italicize_row(t, i);
  std::vector<bool> own_boxes;
  for (const auto* m : rows) own_boxes.push_back(m->boxes_of.empty());
  for (auto [c, lower] : best_cols) mark_best(t, c, lower, detection_cols.count(c) ? own_boxes : std::vector<bool>{});
  std::set<const ModelResult*> noted;  // a model may fill two rows (its tracked one)
  for (const auto* m : rows) {
    if (!noted.insert(m).second) continue;
    if (!m->ok()) t.notes.push_back(m->name + ": " + m->status);
    else if (!m->boxes_of.empty()) t.notes.push_back(m->name + ": distances on the boxes of " + m->boxes_of);
  }
}

std::string config_note(const ModelResult& m) { return m.config.empty() ? "" : " (config " + m.config + ")"; }

// The farthest bin that has scored pairs in the unshifted evaluation of any model.
int farthest_bin(const AblationResults& r) {
  int far = -1;
  for (const auto& m : r.models) {
    const MetricsFile* f = m.at_shift(0);
    if (!f) continue;
    const Json* bins = json_find(f->json, "per_bin");
    if (!bins || !bins->is_array()) continue;
    for (size_t i = 0; i < bins->size(); ++i)
      if (std::isfinite(metric((*bins)[i], {"abs_err"}))) far = std::max(far, int(i));
  }
  return far;
}

std::vector<std::string> bin_labels(const AblationResults& r) {
  for (const auto& m : r.models)
    if (const MetricsFile* f = m.at_shift(0))
      if (const Json* bins = json_find(f->json, "per_bin"); bins && bins->is_array() && bins->size()) {
        std::vector<std::string> out;
        for (const auto& b : *bins) {
          const Json* label = json_find(b, "bin");
          out.push_back(label ? label->get<std::string>() : "?");
        }
        return out;
      }
  return {};
}

double bin_value(const Json& metrics, size_t bin, const std::string& key) {
  const Json* bins = json_find(metrics, "per_bin");
  if (!bins || !bins->is_array() || bin >= bins->size()) return NAN;
  return metric((*bins)[bin], {key});
}

}  // namespace

Table overall_table(const AblationResults& r) {
  Table t("overall", "Overall results on the test split",
          {"Model", "W.Err", "Abs.Err (m)", "P", "R", "mAP@50", "mAP@50:95", "Matched"});
  std::vector<const ModelResult*> rows;
  for (const auto& m : r.models) {
    const MetricsFile* f = m.at_shift(0);
    std::vector<Cell> cells{name_cell(m)};
    for (const char* k : {"w_err", "abs_err", "precision", "recall", "map50", "map50_95"})
      cells.push_back(Cell::number(f ? metric(f->json, {"overall", k}) : NAN, 3));
    cells.push_back(Cell::number(f ? metric(f->json, {"overall", "n_matched"}) : NAN, 0));
    t.add_row(std::move(cells), f ? f->path + config_note(m) : "");
    rows.push_back(&m);
  }
  finish(t, r, rows, {{1, true}, {2, true}, {3, false}, {4, false}, {5, false}, {6, false}}, {3, 4, 5, 6});
  t.notes.push_back("W.Err: confidence-weighted relative error Σc·|d̂−d|/d / Σc; Abs.Err: mean |d̂−d| over matched "
                    "detections (IoU > 0.5); Matched: the pairs those errors are over. Baselines in italics; bold: "
                    "the one best value of a column (none on a tie; box scores of a baseline on another model's "
                    "boxes take no part).");
  return t;
}

Table bins_table(const AblationResults& r) {
  const auto labels = bin_labels(r);
  std::vector<std::string> header{"Model"};
  for (const auto& l : labels) {
    header.push_back(l + " m W.Err");
    header.push_back(l + " m Abs.Err");
  }
  Table t("bins", "Distance errors per ground-truth distance bin", header);
  if (labels.empty()) return t;
  std::vector<const ModelResult*> rows;
  for (const auto& m : r.models) {
    const MetricsFile* f = m.at_shift(0);
    std::vector<Cell> cells{name_cell(m)};
    for (size_t b = 0; b < labels.size(); ++b) {
      cells.push_back(Cell::number(f ? bin_value(f->json, b, "w_err") : NAN, 3));
      cells.push_back(Cell::number(f ? bin_value(f->json, b, "abs_err") : NAN, 3));
    }
    t.add_row(std::move(cells), f ? f->path : "");
    rows.push_back(&m);
  }
  std::vector<std::pair<size_t, bool>> best;
  for (size_t c = 1; c < header.size(); ++c) best.emplace_back(c, true);
  finish(t, r, rows, best);
  return t;
}

Table shift_table(const AblationResults& r) {
  std::vector<double> shifts = r.shift_pp;
  if (shifts.empty()) shifts = {0};
  const int far = farthest_bin(r);
  const auto labels = bin_labels(r);
  const std::string far_name = far >= 0 && far < int(labels.size()) ? labels[far] + " m" : "farthest bin";
  std::vector<std::string> header{"Model"};
  for (double s : shifts) {
    const std::string p = shift_key(s) + " px ";
    header.push_back(p + "Abs.Err");
    if (s != 0) header.push_back(p + "Δ");
    header.push_back(p + "Abs.Err " + far_name);
    if (s != 0) header.push_back(p + "Δ " + far_name);
  }
  Table t("shift", "Robustness to a principal-point shift along x (Abs.Err in m; Δ vs 0 px)", header);
  std::vector<const ModelResult*> rows;
  for (const auto& m : r.models) {
    if (m.shifts.size() < 2 && m.ok()) continue;  // evaluated at one shift only (e.g. equirect input)
    std::vector<Cell> cells{name_cell(m)};
    std::string src;
    const MetricsFile* f0 = m.at_shift(0);
    const double a0 = f0 ? metric(f0->json, {"overall", "abs_err"}) : NAN;
    const double b0 = f0 && far >= 0 ? bin_value(f0->json, far, "abs_err") : NAN;
    for (double s : shifts) {
      const MetricsFile* f = m.at_shift(s);
      const double a = f ? metric(f->json, {"overall", "abs_err"}) : NAN;
      const double b = f && far >= 0 ? bin_value(f->json, far, "abs_err") : NAN;
      cells.push_back(Cell::number(a, 3));
      if (s != 0) cells.push_back(Cell::number(a - a0, 3, true));
      cells.push_back(Cell::number(b, 3));
      if (s != 0) cells.push_back(Cell::number(b - b0, 3, true));
      if (f) src += (src.empty() ? "" : " ") + f->path;
    }
    t.add_row(std::move(cells), src);
    rows.push_back(&m);
  }
  if (t.empty()) return t;
  std::vector<std::pair<size_t, bool>> best;
  for (size_t c = 1; c < header.size(); ++c)
    if (header[c].find("Δ") == std::string::npos) best.emplace_back(c, true);
  finish(t, r, rows, best);
  for (const auto& m : r.models)
    if (m.ok() && m.shifts.size() < 2)
      t.notes.push_back(m.name + ": not in the shift study (evaluated at 0 px only)");
  return t;
}

// The condition of a tracked sequence (its metrics.json "sequence"), or "".
std::string tracked_condition(const MetricsFile& f) {
  const Json* c = json_find(f.json, "sequence");
  c = c ? json_find(*c, "condition") : nullptr;
  return c && c->is_string() ? c->get<std::string>() : "";
}

// A tracked row of the condition table: per condition, the tracked range's
// W.Err and Abs.Err pooled over the model's sequences of that condition.
std::vector<Cell> tracked_cells(const ModelResult& m, const std::set<std::string>& groups) {
  std::vector<Cell> cells{Cell::label(m.name + " (tracked)", m.baseline())};
  for (const auto& g : groups) {
    double n = 0, abs_sum = 0, w_sum = 0;
    for (const auto& [seq, f] : m.tracking) {
      if (tracked_condition(f) != g) continue;
      const double k = metric(f.json, {"distance", "tracked", "n"});
      if (!(k > 0)) continue;
      n += k;
      abs_sum += k * metric(f.json, {"distance", "tracked", "abs_err"});
      w_sum += k * metric(f.json, {"distance", "tracked", "w_err"});
    }
    cells.push_back(Cell::number(n > 0 ? w_sum / n : NAN, 3));
    cells.push_back(Cell::number(n > 0 ? abs_sum / n : NAN, 3));
    cells.push_back(Cell::number(NAN, 3));
  }
  return cells;
}

std::string tracked_rows_note(const AblationResults& r, const std::set<std::string>& groups) {
  for (const auto& m : r.models)
    for (const auto& [seq, f] : m.tracking)
      if (groups.count(tracked_condition(f)))
        return "(tracked): the track's filtered range on the tracking sequences of each condition (omnidist track, "
               "docs/tracking.md), pooled over their matched objects.";
  return "";
}

Table condition_table(const AblationResults& r) {
  std::set<std::string> groups;
  for (const auto& m : r.models) {
    if (const MetricsFile* f = m.at_shift(0))
      if (const Json* g = json_find(f->json, "per_group"); g && g->is_object())
        for (const auto& kv : g->items()) groups.insert(kv.key());
    for (const auto& [seq, f] : m.tracking)
      if (const std::string c = tracked_condition(f); !c.empty()) groups.insert(c);
  }
  std::vector<std::string> header{"Model"};
  for (const auto& g : groups)
    for (const char* k : {" W.Err", " Abs.Err", " mAP@50"}) header.push_back(g + k);
  Table t("condition", "Results per motion condition", header);
  if (groups.size() < 2) return Table("condition", t.title, header);
  std::vector<const ModelResult*> rows;
  for (const auto& m : r.models) {
    const MetricsFile* f = m.at_shift(0);
    std::vector<Cell> cells{name_cell(m)};
    for (const auto& g : groups) {
      cells.push_back(Cell::number(f ? metric(f->json, {"per_group", g, "overall", "w_err"}) : NAN, 3));
      cells.push_back(Cell::number(f ? metric(f->json, {"per_group", g, "overall", "abs_err"}) : NAN, 3));
      cells.push_back(Cell::number(f ? metric(f->json, {"per_group", g, "overall", "map50"}) : NAN, 3));
    }
    t.add_row(std::move(cells), f ? f->path : "");
    rows.push_back(&m);
    bool tracked = false;
    for (const auto& [seq, tf] : m.tracking) tracked = tracked || groups.count(tracked_condition(tf));
    if (tracked) {  // the same model's tracked range on the sequences of each condition
      std::string src;
      for (const auto& [seq, tf] : m.tracking) src += (src.empty() ? "" : " ") + tf.path;
      t.add_row(tracked_cells(m, groups), src);
      rows.push_back(&m);
    }
  }
  if (!tracked_rows_note(r, groups).empty()) t.notes.push_back(tracked_rows_note(r, groups));
  std::vector<std::pair<size_t, bool>> best;
  std::set<size_t> detection;
  for (size_t c = 1; c < header.size(); ++c) {
    const bool map = header[c].find("mAP") != std::string::npos;
    best.emplace_back(c, !map);
    if (map) detection.insert(c);
  }
  finish(t, r, rows, best, detection);
  return t;
}

// "301.2–315.8" from speed.json's min_ms / max_ms: how far one median can be
// trusted (files written before they were recorded show "–").
std::string spread(const Json* j) {
  const double lo = j ? metric(*j, {"min_ms"}) : NAN, hi = j ? metric(*j, {"max_ms"}) : NAN;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return "–";
  return fmt::format("{:.1f}–{:.1f}", lo, hi);
}

// A string field of speed.json, "–" when absent (files written before it was recorded).
std::string text_field(const Json* j, const char* key) {
  const Json* v = j ? json_find(*j, key) : nullptr;
  return v && v->is_string() ? v->get<std::string>() : "–";
}

Table speed_table(const AblationResults& r) {
  Table t("speed", "Inference speed (forward + NMS, batch 1)",
          {"Model", "Image size", "FPS", "Median (ms)", "Min–max (ms)", "Runs", "Device", "Threads", "Precision"});
  std::vector<const ModelResult*> rows;
  std::vector<std::string> depth_notes, load_notes;
  for (const auto& m : r.models) {
    if (!m.speed && m.ok()) continue;  // e.g. Y7-Geo: the detector's speed plus geometry
    const Json* j = m.speed ? &m.speed->json : nullptr;
    // Timed on a busy machine (speed.json "loaded"): the spread says so, and a note says why.
    const Json* loaded = j ? json_find(*j, "loaded") : nullptr;
    const bool busy = loaded && loaded->is_boolean() && loaded->get<bool>();
    if (busy) load_notes.push_back(m.name + ": timed under load (" + text_field(j, "load_note") + ")");
    const double sz = j ? metric(*j, {"imgsz"}) : NAN;
    std::vector<Cell> cells{name_cell(m),
                            Cell::label(std::isfinite(sz) ? shift_key(sz) + "×" + shift_key(sz) : "–"),
                            Cell::number(j ? metric(*j, {"fps"}) : NAN, 2),
                            Cell::number(j ? metric(*j, {"median_ms"}) : NAN, 1),
                            Cell::label(spread(j) + (busy ? " (loaded)" : "")),
                            Cell::number(j ? metric(*j, {"iters"}) : NAN, 0),
                            Cell::label(text_field(j, "device")),
                            Cell::number(j ? metric(*j, {"threads"}) : NAN, 0),
                            Cell::label(text_field(j, "precision"))};
    t.add_row(std::move(cells), m.speed ? m.speed->path : "");
    rows.push_back(&m);
    if (const Json* dm = j ? json_find(*j, "depth_model") : nullptr; dm && dm->is_string())
      depth_notes.push_back(m.name + ": the detector plus the depth model on the whole image (" + dm->get<std::string>() + ").");
  }
  finish(t, r, rows, {{2, false}});
  t.notes.push_back("Median of the timed runs after the warm-up; min–max: their spread on this machine.");
  for (auto& n : depth_notes) t.notes.push_back(std::move(n));
  for (auto& n : load_notes) t.notes.push_back(std::move(n) + ": the machine was busy; time it again on an idle one.");
  return t;
}

// One row per (model, sequence) that was tracked (docs/tracking.md).
Table tracking_table(const AblationResults& r) {
  Table t("tracking", "Tracking with distance (omnidist track, scored by eval-track)",
          {"Model", "Sequence", "MOTA", "IDF1", "HOTA", "ID sw.", "Abs.Err per frame (m)", "Abs.Err tracked (m)",
           "Range rate err. (m/s)"});
  for (const auto& m : r.models)
    for (const auto& [seq, f] : m.tracking) {
      const Json& j = f.json;
      t.add_row({name_cell(m), Cell::label(seq), Cell::number(metric(j, {"mot", "mota"}), 3),
                 Cell::number(metric(j, {"mot", "idf1"}), 3), Cell::number(metric(j, {"mot", "hota"}), 3),
                 Cell::number(metric(j, {"mot", "id_switches"}), 0),
                 Cell::number(metric(j, {"distance", "per_frame", "abs_err"}), 3),
                 Cell::number(metric(j, {"distance", "tracked", "abs_err"}), 3),
                 Cell::number(metric(j, {"range_rate", "abs_err"}), 3)},
                f.path);
    }
  t.notes.push_back("Distance errors on the tracks matched to ground truth (IoU >= 0.5): each frame's own estimate "
                    "against the track's filtered range, on the same objects.");
  return t;
}

// The scores at nominal `level` of metrics.json's distance_interval.at_levels ({} when absent).
static Json interval_scores(const Json& di, double level) {
  if (const Json* at = json_find(di, "at_levels"); at && at->is_array())
    for (const auto& s : *at)
      if (const Json* l = json_find(s, "level"); l && l->is_number() && std::abs(l->get<double>() - level) < 1e-9) return s;
  return Json::object();
}

// One row per model whose test metrics carry calibrated intervals, and one
// for the constant-width baseline fitted on the same validation pairs.
Table intervals_table(const AblationResults& r) {
  Table t("intervals", "Distance intervals (split-conformal on val, scored on the test split)",
          {"Model", "Pairs", "NLL (m)", "Cov. 50%", "Cov. 80%", "Cov. 90%", "Cov. 95%", "Width 90% (m)",
           "IS 90% (m)"});
  for (const auto& m : r.models) {
    const MetricsFile* f = m.at_shift(0);
    const Json* di = f ? json_find(f->json, "distance_interval") : nullptr;
    if (!di || !di->is_object()) continue;
    const Json* groups = json_find(*di, "calibration_groups");
    const bool per_bin = groups && groups->is_array() && !groups->empty();  // eval.interval_groups: distance
    for (const bool constant : {false, true}) {
      const std::string p = constant ? "constant_" : "";
      const std::string name = constant ? m.name + " (constant width)" : per_bin ? m.name + " (per-bin calibration)" : m.name;
      std::vector<Cell> row{Cell::label(name, constant),
                            Cell::number(metric(*di, {"n"}), 0),
                            Cell::number(metric(*di, {constant ? "nll_constant" : "nll"}), 3)};
      for (double l : {0.5, 0.8, 0.9, 0.95}) row.push_back(Cell::number(metric(interval_scores(*di, l), {p + "coverage"}), 3));
      row.push_back(Cell::number(metric(interval_scores(*di, 0.9), {p + "width"}), 3));
      row.push_back(Cell::number(metric(interval_scores(*di, 0.9), {p + "interval_score"}), 3));
      t.add_row(row, f->path);
    }
  }
  t.notes.push_back("Coverage: share of matched test objects whose true distance lies in the interval at that "
                    "nominal level. NLL: mean negative log-density of the true distance in metres. IS: interval "
                    "score (width plus 2/alpha times the miss; lower is better). Constant width: one scale for every "
                    "object, fitted on the same validation pairs. Per-bin calibration: one quantile per bin of the "
                    "predicted distance (eval.interval_groups: distance; docs/metrics.md \"Distance intervals\").");
  return t;
}

std::vector<Table> paper_tables(const AblationResults& r) {
  std::vector<Table> out;
  for (auto&& t : {overall_table(r), bins_table(r), shift_table(r), condition_table(r), speed_table(r), tracking_table(r),
                   intervals_table(r)})
    if (!t.empty()) out.push_back(t);
  return out;
}

}  // namespace omnidist::report
