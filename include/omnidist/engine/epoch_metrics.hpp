#pragma once
// One epoch's metrics, in the order they were put (Detectron2's EventStorage,
// one row per epoch): the standard hooks write them (train losses, learning
// rates, validation values, fitness, timing), the writers read them
// (results.csv, TensorBoard, the terminal's epoch row). The trainer clears the
// store when an epoch begins; keys of an epoch without validation are absent.
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace omnidist::engine {

class EpochMetrics {
 public:
  using Values = std::vector<std::pair<std::string, double>>;

  void clear() { values_.clear(); }
  /// Appends `key`, or gives an existing key the new value in its first place.
  void put(const std::string& key, double value);
  void put(const Values& values);
  std::optional<double> get(const std::string& key) const;
  const Values& values() const { return values_; }

 private:
  Values values_;
};

}  // namespace omnidist::engine
