#pragma once
// Atomic file writes: write to `<path>.tmp.<pid>` in the same folder, fsync,
// rename over the target, fsync the folder. A crash (even kill -9) leaves
// either the old file or the new one, never a torn one.
#include <functional>
#include <string>

namespace omnidist {

void write_file_atomic(const std::string& path, const std::string& bytes);
/// For writers that need a path (e.g. torch::save): `write(tmp_path)` writes
/// the temporary file, which is then renamed atomically onto `path`.
void write_atomic_via(const std::string& path, const std::function<void(const std::string&)>& write);
/// Whole file into a string; InputError naming the file if unreadable.
std::string read_file(const std::string& path);
/// mkdir -p
void make_dirs(const std::string& path);

}  // namespace omnidist
