#pragma once
// An exclusive lock on a run folder: flock() on <folder>/train.lock, held for
// the life of the object. The kernel drops it when the process dies (even by
// kill -9), so a stale lock never blocks a later --resume. The file records
// the holder's pid and host so the error can name the other process.
#include <string>

namespace omnidist {

class RunLock {
 public:
  /// Takes the lock or throws Error naming the folder and the other process.
  explicit RunLock(const std::string& folder);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace omnidist
