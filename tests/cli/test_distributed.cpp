// Distributed training through the real binary: N Gloo processes on loopback
// against 1 process on the same global batch, and a worker killed mid-run.
#include "catch_torch.hpp"

#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "test_support.hpp"

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
int run(const std::string& cmd) {
  int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : 128;
}
torch::Tensor load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(f)), {});
  REQUIRE(!bytes.empty());
  return torch::pickle_load(bytes).toTensor();
}
}  // namespace

TEST_CASE("2 Gloo processes train to the weights of 1 process on the same global batch", "[distributed]") {
  auto d = omnidist::test::temp_dir("ddp");
  auto w1 = (d / "w1.pt").string(), w2 = (d / "w2.pt").string();
  REQUIRE(run(exe() + " ddp-check --nproc 1 --steps 12 --batch 8 --out " + w1 + " 2>/dev/null") == 0);
  REQUIRE(run(exe() + " ddp-check --nproc 2 --steps 12 --batch 8 --out " + w2 + " 2>/dev/null") == 0);
  auto a = load(w1), b = load(w2);
  REQUIRE(a.sizes() == b.sizes());
  CHECK(torch::allclose(a, b, 1e-5, 1e-6));
  // And the training moved the weights (the check is not vacuous).
  REQUIRE(run(exe() + " ddp-check --nproc 1 --steps 1 --batch 8 --out " + w1 + " 2>/dev/null") == 0);
  CHECK_FALSE(torch::allclose(load(w1), b, 1e-3, 1e-3));
}

TEST_CASE("a worker that dies ends the whole run with an error in bounded time", "[distributed]") {
  auto t0 = std::chrono::steady_clock::now();
  int rc = run(exe() + " ddp-check --nproc 2 --steps 1000 --kill-rank 1 --kill-after 2 --timeout 30 2>/dev/null");
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(rc != 0);
  CHECK(s < 60.0);  // a bound on a hang, not a performance figure
}

TEST_CASE("a rendezvous nobody joins times out with a clear error", "[distributed]") {
  // One rank of a world of 2, with no peer: the store times out.
  int port = 20000 + (::getpid() % 20000);
  std::string env = "RANK=0 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " ";
  auto t0 = std::chrono::steady_clock::now();
  int rc = run(env + exe() + " ddp-check --steps 1 --timeout 3 2>/dev/null");
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(rc != 0);
  CHECK(s < 30.0);
}
