// kill -9 in the middle of writes never leaves a torn file: the target always
// holds one complete version (the old or the new), never a mix or a prefix.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "omnidist/core/atomic_file.hpp"
#include "test_support.hpp"

TEST_CASE("kill -9 during atomic writes leaves a complete file", "[core][atomic]") {
  auto d = omnidist::test::temp_dir("atomic_kill");
  const std::string path = (d / "last.ckpt").string();
  auto version = [](int v) { return std::string(4 << 20, static_cast<char>('a' + v % 26)); };  // 4 MiB
  omnidist::write_file_atomic(path, version(0));
  for (int round = 0; round < 5; ++round) {
    pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {  // the child rewrites the file as fast as it can
      for (int v = 1;; ++v) omnidist::write_file_atomic(path, version(v));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(30 + 17 * round));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    auto text = omnidist::read_file(path);
    REQUIRE(text.size() == (4u << 20));
    CHECK(text.find_first_not_of(text[0]) == std::string::npos);  // one version, whole
  }
}
