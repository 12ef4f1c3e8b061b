#pragma once
// Test-only fault injection: lets the kill tests stop the real binary at an
// exact moment of a file write. Inert unless $OMNIDIST_FAULT is set:
//
//   OMNIDIST_FAULT=<point>:<file>[:<n>]
//     point: before_rename (temporary file complete, not yet renamed)
//            after_rename  (renamed into place, folder not yet synced)
//            disk_full     (the write fails as on a full disk, half written; for
//                          detect's overlay video <stem>.mp4: the file comes out cut in half)
//            sigint        (the trainer raises SIGINT before a step; file = step_<global iteration>)
//            sigterm_parent (the trainer sends SIGTERM to its parent, e.g. the --nproc
//                          launcher, before a step; file = step_<global iteration>)
//            nan_loss      (the trainer's loss at that step is NaN; file = step_<global iteration>)
//     file:  base name of the target (last.ckpt, best.ckpt, results.csv)
//     n:     act on the n-th such write of the process (default 1)
//
//   OMNIDIST_FAULT_RANK=<r>: only the data-parallel worker with RANK=r acts.
//
// before_rename / after_rename kill the process with SIGKILL (what kill -9
// does, no cleanup runs); disk_full makes the write throw. Never set in
// production; documented in docs/training.md.
#include <string>

namespace omnidist {

/// Called at the named point of writing `path`; acts when $OMNIDIST_FAULT names it.
void fault_point(const char* point, const std::string& path);
/// True (once, at the n-th call) when $OMNIDIST_FAULT names this point and
/// file: for faults the caller itself injects (nan_loss).
bool fault_requested(const char* point, const std::string& path);

}  // namespace omnidist
