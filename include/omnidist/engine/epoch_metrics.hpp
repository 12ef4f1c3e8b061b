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

  void clear() {
    values_.clear();
    texts_.clear();
  }
  /// Appends `key`, or gives an existing key the new value in its first place.
  void put(const std::string& key, double value);
  void put(const Values& values);
  std::optional<double> get(const std::string& key) const;
  const Values& values() const { return values_; }
  /// Text cells (results.csv only, after the numbers), e.g. the precision that ran.
  void put_text(const std::string& key, const std::string& text);
  const std::vector<std::pair<std::string, std::string>>& texts() const { return texts_; }

 private:
  Values values_;
  std::vector<std::pair<std::string, std::string>> texts_;
};

}  // namespace omnidist::engine
