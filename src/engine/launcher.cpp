#include "omnidist/engine/launcher.hpp"

#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <atomic>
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

// SIGINT / SIGTERM sent to the launcher: recorded here, forwarded by the wait
// loop. The workers run in process groups of their own, so a terminal's
// Ctrl-C reaches them once, through the launcher, never twice (a second
// signal would make them exit without saving).
std::atomic<int> g_forward{0};
void on_launcher_signal(int sig) { g_forward = sig; }

struct SignalForwarding {
  struct sigaction old_int {}, old_term {};
  SignalForwarding() {
    struct sigaction sa {};
    sa.sa_handler = on_launcher_signal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGTERM, &sa, &old_term);
    // A launcher started with SIGINT ignored (in the background of a script)
    // keeps ignoring it, and so do its workers: what the shell asked for.
    ::sigaction(SIGINT, nullptr, &old_int);
    if (old_int.sa_handler != SIG_IGN) ::sigaction(SIGINT, &sa, nullptr);
  }
  ~SignalForwarding() {
    ::sigaction(SIGTERM, &old_term, nullptr);
    ::sigaction(SIGINT, &old_int, nullptr);
    g_forward = 0;
  }
};

void signal_all(const std::vector<pid_t>& pids, int sig) {
  for (pid_t q : pids)
    if (q > 0) ::kill(q, sig);
}

// A worker stopped by SIGINT/SIGTERM after its save exits 128 + signal.
bool is_interrupt_exit(int status) {
  return WIFEXITED(status) && (WEXITSTATUS(status) == 128 + SIGINT || WEXITSTATUS(status) == 128 + SIGTERM);
}

// Each worker's exit code (128 + signal when killed), by rank.
int exit_code_of(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }

// One pass of the wait loop: forwards a pending signal, reaps one worker if
// one ended (its rank and status, its code into `codes`), or sleeps briefly.
std::pair<int, int> poll_workers(std::vector<pid_t>& pids, std::vector<int>& codes) {
  if (const int sig = g_forward.exchange(0)) {
    spdlog::info("launcher: forwarding signal {} to the workers", sig);
    signal_all(pids, sig);
  }
  int status = 0;
  const pid_t p = ::waitpid(-1, &status, WNOHANG);
  if (p > 0) {
    const int r = rank_of(pids, p);
    if (r >= 0) pids[r] = -1, codes[r] = exit_code_of(status);
    return {r, status};
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return {-1, 0};
}

// Waits up to `seconds` for the remaining workers (forwarding signals), then
// SIGTERM, a grace period, SIGKILL.
void end_survivors(std::vector<pid_t>& pids, std::vector<int>& codes, int& alive, int wait_s, int grace_s) {
  for (int phase = 0; phase < 2 && alive > 0; ++phase) {
    if (phase == 1) signal_all(pids, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(phase == 0 ? wait_s : grace_s);
    while (alive > 0 && std::chrono::steady_clock::now() < deadline)
      if (poll_workers(pids, codes).first >= 0) --alive;
  }
  signal_all(pids, SIGKILL);
}

// Waits for every worker. A failure ends the others (SIGTERM, then SIGKILL);
// an interrupted worker (exit 128 + signal, after rank 0's save) leaves the
// others time to stop at the same step, never cutting a save short.
LaunchResult wait_for_workers(std::vector<pid_t>& pids, int grace_s, int save_grace_s) {
  LaunchResult res;
  std::vector<int> codes(pids.size(), 0);
  int alive = int(pids.size());
  while (alive > 0) {
    const auto [r, status] = poll_workers(pids, codes);
    if (r < 0) continue;
    --alive;
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (ok || res.failed_rank >= 0) continue;
    res.failed_rank = r;
    res.exit_code = is_interrupt_exit(status) ? WEXITSTATUS(status) : 1;
    res.reason = "rank " + std::to_string(r) + " " + describe(status);
    if (is_interrupt_exit(status)) {
      end_survivors(pids, codes, alive, save_grace_s, grace_s);
    } else {
      spdlog::error("worker {}: ending the run", res.reason);
      end_survivors(pids, codes, alive, 0, grace_s);
    }
  }
  std::string all;
  for (size_t k = 0; k < codes.size(); ++k) all += (k ? ", " : "") + std::to_string(codes[k]);
  if (res.failed_rank >= 0) res.reason += " (exit codes by rank: " + all + ")";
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
  SignalForwarding forwarding;  // before the first fork: no signal is lost in between
  for (int r = 0; r < o.nproc; ++r) {
    pid_t pid = ::fork();
    OD_CHECK(pid >= 0, "fork(): ", std::strerror(errno));
    if (pid == 0) {
      ::setpgid(0, 0);                      // signals reach the workers through the launcher only
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);   // a launcher killed outright still stops (and saves) its workers
      ::execve(args[0], args.data(), envp[r].data());
      ::_exit(127);
    }
    pids[r] = pid;
  }
  spdlog::info("launched {} workers (rendezvous 127.0.0.1:{})", o.nproc, port);
  return wait_for_workers(pids, o.grace_s, o.save_grace_s);
}

}  // namespace omnidist::engine
