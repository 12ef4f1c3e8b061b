#pragma once
// PNG plots of a run's results.csv (losses, metrics, distance errors, lr).
#include <string>

namespace omnidist::engine {

/// Render `csv_path` (a run's results.csv) into a 3×2 grid of plots at
/// `png_path`. Returns false when the file has no rows yet.
bool plot_results(const std::string& csv_path, const std::string& png_path);

}  // namespace omnidist::engine
