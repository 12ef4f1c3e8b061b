#include "omnidist/data/diagnostics.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace omnidist::data {

std::string Issue::str() const {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line);
  return s + ": " + message;
}

void Diagnostics::warn(const std::string& file, long line, const std::string& message) {
  std::lock_guard<std::mutex> lk(mu_);
  issues_.push_back(Issue{file, line, message});
  if (quiet_) return;
  if (issues_.size() <= kLogLimit) {
    spdlog::warn("{}", issues_.back().str());
  } else if (issues_.size() == kLogLimit + 1) {
    spdlog::warn("more data problems follow; not logging them one by one "
                 "(`omnidist dataset check` lists all)");
  }
}

size_t Diagnostics::count() const {
  std::lock_guard<std::mutex> lk(mu_);
  return issues_.size();
}

std::vector<Issue> Diagnostics::issues() const {
  std::vector<Issue> out;
  {
    std::lock_guard<std::mutex> lk(mu_);
    out = issues_;
  }
  std::stable_sort(out.begin(), out.end(), [](const Issue& a, const Issue& b) {
    return a.file != b.file ? a.file < b.file : a.line < b.line;
  });
  return out;
}

void Diagnostics::clear() {
  std::lock_guard<std::mutex> lk(mu_);
  issues_.clear();
}

void Diagnostics::set_quiet(bool q) {
  std::lock_guard<std::mutex> lk(mu_);
  quiet_ = q;
}

}  // namespace omnidist::data
