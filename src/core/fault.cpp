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

void fault_point(const char* point, const std::string& path) {
  FaultSpec* f = spec();
  if (!f || f->point != point || std::filesystem::path(path).filename() != f->file) return;
  static std::mutex mu;
  std::lock_guard<std::mutex> lk(mu);
  if (++f->seen != f->nth) return;
  if (f->point == "sigint") {  // as if Ctrl-C arrived now (the handler decides)
    ::raise(SIGINT);
    return;
  }
  if (f->point == "disk_full") throw InputError(path, 0, "write failed: No space left on device (OMNIDIST_FAULT)");
  ::kill(::getpid(), SIGKILL);
  ::pause();
}

}  // namespace omnidist
