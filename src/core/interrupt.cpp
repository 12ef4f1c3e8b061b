#include "omnidist/core/interrupt.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>

namespace omnidist {

namespace {
std::atomic<int> g_signal{0};
struct sigaction g_old_int, g_old_term;

void on_signal(int sig) {
  if (g_signal.exchange(sig) != 0) {
    static const char msg[] = "\nsecond signal: exiting now without saving\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(128 + sig);
  }
  static const char msg[] = "\nsignal received: stopping after the current step and saving last.ckpt "
                            "(send it again to exit at once)\n";
  (void)!::write(2, msg, sizeof msg - 1);
}
}  // namespace

InterruptGuard::InterruptGuard() {
  g_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGINT, &sa, &g_old_int);
  ::sigaction(SIGTERM, &sa, &g_old_term);
}

InterruptGuard::~InterruptGuard() {
  ::sigaction(SIGINT, &g_old_int, nullptr);
  ::sigaction(SIGTERM, &g_old_term, nullptr);
}

int interrupt_signal() { return g_signal.load(); }

}  // namespace omnidist
