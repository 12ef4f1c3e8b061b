#pragma once
// Test-only fault injection: lets the kill tests stop the real binary at an
// exact moment of a file write. Inert unless $OMNIDIST_FAULT is set:
//
//   OMNIDIST_FAULT=<point>:<file>[:<n>]
//     point: before_rename (temporary file complete, not yet renamed)
//            after_rename  (renamed into place, folder not yet synced)
//            disk_full     (the write fails as on a full disk, half written)
//            sigint        (the trainer raises SIGINT before a step; file = step_<global iteration>)
//     file:  base name of the target (last.ckpt, best.ckpt, results.csv)
//     n:     act on the n-th such write of the process (default 1)
//
// before_rename / after_rename kill the process with SIGKILL (what kill -9
// does, no cleanup runs); disk_full makes the write throw. Never set in
// production; documented in docs/training.md.
#include <string>

namespace omnidist {

/// Called at the named point of writing `path`; acts when $OMNIDIST_FAULT names it.
void fault_point(const char* point, const std::string& path);

}  // namespace omnidist
