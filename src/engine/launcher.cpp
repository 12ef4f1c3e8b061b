#include "omnidist/engine/launcher.hpp"

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>
#include <thread>

#include "omnidist/core/error.hpp"

extern char** environ;

namespace omnidist::engine {

int free_port() {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  OD_CHECK(fd >= 0, "socket(): ", std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  OD_CHECK(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0, "bind(): ", std::strerror(errno));
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

std::string self_exe() {
  char buf[4096];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  OD_CHECK(n > 0, "cannot resolve /proc/self/exe");
  buf[n] = 0;
  return buf;
}

namespace {
std::string describe(int status) {
  if (WIFEXITED(status)) return "exited with code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "stopped";
}
}  // namespace

namespace {

// Each rank's environment: ours without the rendezvous variables, plus its own.
std::vector<std::vector<std::string>> worker_environments(int nproc, int port) {
  std::vector<std::string> base_env;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    for (auto* k : {"RANK=", "WORLD_SIZE=", "LOCAL_RANK=", "MASTER_ADDR=", "MASTER_PORT="})
      if (kv.rfind(k, 0) == 0) kv.clear();
    if (!kv.empty()) base_env.push_back(kv);
  }
  std::vector<std::vector<std::string>> envs(nproc, base_env);
  for (int r = 0; r < nproc; ++r) {
    envs[r].push_back("RANK=" + std::to_string(r));
    envs[r].push_back("LOCAL_RANK=" + std::to_string(r));
    envs[r].push_back("WORLD_SIZE=" + std::to_string(nproc));
    envs[r].push_back("MASTER_ADDR=127.0.0.1");
    envs[r].push_back("MASTER_PORT=" + std::to_string(port));
  }
  return envs;
}

int rank_of(const std::vector<pid_t>& pids, pid_t p) {
  for (size_t r = 0; r < pids.size(); ++r)
    if (pids[r] == p) return int(r);
  return -1;
}

// After the first failure: SIGTERM to the survivors, a grace period, then SIGKILL.
void end_survivors(std::vector<pid_t>& pids, int& alive, int grace_s) {
  for (pid_t q : pids)
    if (q > 0) ::kill(q, SIGTERM);
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(grace_s);
  while (alive > 0 && std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    pid_t q = ::waitpid(-1, &status, WNOHANG);
    if (q > 0) {
      int rq = rank_of(pids, q);
      if (rq >= 0) pids[rq] = -1, --alive;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  for (pid_t q : pids)
    if (q > 0) ::kill(q, SIGKILL);
}

// Waits for every worker; the first to fail ends the others.
LaunchResult wait_for_workers(std::vector<pid_t>& pids, int grace_s) {
  LaunchResult res;
  int alive = int(pids.size());
  while (alive > 0) {
    int status = 0;
    pid_t p = ::waitpid(-1, &status, 0);
    if (p < 0) {
      if (errno == EINTR) continue;
      break;
    }
    int r = rank_of(pids, p);
    if (r < 0) continue;
    pids[r] = -1;
    --alive;
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (!ok && res.failed_rank < 0) {
      res.failed_rank = r;
      res.exit_code = 1;
      res.reason = "rank " + std::to_string(r) + " " + describe(status);
      spdlog::error("worker {}: ending the run", res.reason);
      end_survivors(pids, alive, grace_s);
    }
  }
  return res;
}

}  // namespace

LaunchResult launch_local(const LaunchOptions& o) {
  OD_CHECK(o.nproc >= 1, "--nproc must be >= 1");
  OD_CHECK(!o.argv.empty(), "launcher: no command");
  const int port = o.master_port > 0 ? o.master_port : free_port();
  std::vector<pid_t> pids(o.nproc, -1);
  // Everything the child needs is built before fork(): only exec after it.
  std::vector<char*> args;
  for (auto& s : o.argv) args.push_back(const_cast<char*>(s.c_str()));
  args.push_back(nullptr);
  const auto envs = worker_environments(o.nproc, port);
  std::vector<std::vector<char*>> envp(o.nproc);
  for (int r = 0; r < o.nproc; ++r) {
    for (auto& s : envs[r]) envp[r].push_back(const_cast<char*>(s.c_str()));
    envp[r].push_back(nullptr);
  }
  for (int r = 0; r < o.nproc; ++r) {
    pid_t pid = ::fork();
    OD_CHECK(pid >= 0, "fork(): ", std::strerror(errno));
    if (pid == 0) {
      ::execve(args[0], args.data(), envp[r].data());
      ::_exit(127);
    }
    pids[r] = pid;
  }
  spdlog::info("launched {} workers (rendezvous 127.0.0.1:{})", o.nproc, port);
  return wait_for_workers(pids, o.grace_s);
}

}  // namespace omnidist::engine
