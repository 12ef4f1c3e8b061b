#pragma once
// SIGINT / SIGTERM during training: the first signal asks the loop to stop
// after the current step (the trainer then saves last.ckpt and exits
// non-zero); a second one exits at once (status 128 + signal).
namespace omnidist {

class InterruptGuard {
 public:
  /// Installs the handlers; the destructor restores the previous ones.
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
};

/// The signal received since the guard was installed (0: none).
int interrupt_signal();

}  // namespace omnidist
