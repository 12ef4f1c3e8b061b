#pragma once
// Counted warnings about bad input. Readers that meet a malformed line, a
// corrupt image or an impossible value record an Issue here (file + line) and
// go on; `dataset check` prints them all, the loader logs a count.
// Thread-safe: loader workers share one instance.
#include <mutex>
#include <string>
#include <vector>

namespace omnidist::data {

struct Issue {
  std::string file;
  long line = 0;  ///< 1-based; 0 = the whole file
  std::string message;
  std::string str() const;  ///< "file:line: message"
};

class Diagnostics {
 public:
  Diagnostics() = default;
  Diagnostics(const Diagnostics&) = delete;
  Diagnostics& operator=(const Diagnostics&) = delete;

  /// Record a problem. Logged at warn level for the first kLogLimit issues;
  /// the rest are counted and kept but not logged.
  void warn(const std::string& file, long line, const std::string& message);
  size_t count() const;
  /// A copy, sorted by file then line (stable): loader workers record in
  /// whatever order they finish, the report is the same every run.
  std::vector<Issue> issues() const;
  void clear();
  /// Do not log at all (dataset check prints the list itself).
  void set_quiet(bool q);

 private:
  mutable std::mutex mu_;
  std::vector<Issue> issues_;
  static constexpr size_t kLogLimit = 20;
  bool quiet_ = false;
};

}  // namespace omnidist::data
