#include "omnidist/core/fault.hpp"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>

#include "omnidist/core/error.hpp"

namespace omnidist {

namespace {
struct FaultSpec {
  std::string point, file;
  int nth = 1;
  int seen = 0;
};
FaultSpec* spec() {
  static FaultSpec* s = []() -> FaultSpec* {
    const char* env = std::getenv("OMNIDIST_FAULT");
    if (!env || !*env) return nullptr;
    // OMNIDIST_FAULT_RANK=r: only the process with RANK=r (a data-parallel worker) acts.
    if (const char* only = std::getenv("OMNIDIST_FAULT_RANK"); only && *only) {
      const char* rank = std::getenv("RANK");
      if (std::string(rank ? rank : "0") != only) return nullptr;
    }
    std::string v = env;
    auto a = v.find(':');
    if (a == std::string::npos) return nullptr;
    auto* f = new FaultSpec;
    f->point = v.substr(0, a);
    std::string rest = v.substr(a + 1);
    if (auto b = rest.find(':'); b != std::string::npos) {
      f->nth = std::atoi(rest.substr(b + 1).c_str());
      rest.resize(b);
    }
    f->file = rest;
    return f;
  }();
  return s;
}
}  // namespace

bool fault_requested(const char* point, const std::string& path) {
  FaultSpec* f = spec();
  if (!f || f->point != point || std::filesystem::path(path).filename() != f->file) return false;
  static std::mutex mu;
  std::lock_guard<std::mutex> lk(mu);
  return ++f->seen == f->nth;
}

void fault_point(const char* point, const std::string& path) {
  if (!fault_requested(point, path)) return;
  const std::string p = point;
  if (p == "sigint") {  // as if Ctrl-C arrived now (the handler decides)
    ::raise(SIGINT);
    return;
  }
  if (p == "sigterm_parent") {  // as if `kill -TERM` reached the launcher now
    ::kill(::getppid(), SIGTERM);
    return;
  }
  if (p == "nan_loss") return;  // the caller poisons its loss (fault_requested)
  if (p == "disk_full") throw InputError(path, 0, "write failed: No space left on device (OMNIDIST_FAULT)");
  ::kill(::getpid(), SIGKILL);
  ::pause();
}

}  // namespace omnidist
