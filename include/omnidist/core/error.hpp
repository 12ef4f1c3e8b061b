#pragma once
// Errors that say where: every user-facing failure names the file, line or
// config key it came from, so a message alone is enough to fix the input.
#include <sstream>
#include <stdexcept>
#include <string>

namespace omnidist {

/// Base error of the project. `what()` is the full message including context.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& msg) : std::runtime_error(msg) {}
};

/// Bad user input in a file: "<file>:<line>: <msg>" (line 0 = whole file).
class InputError : public Error {
 public:
  InputError(std::string file, long line, const std::string& msg)
      : Error(format(file, line, msg)), file_(std::move(file)), line_(line) {}
  const std::string& file() const { return file_; }
  long line() const { return line_; }

 private:
  static std::string format(const std::string& f, long line, const std::string& m) {
    std::ostringstream os;
    os << f;
    if (line > 0) os << ":" << line;
    os << ": " << m;
    return os.str();
  }
  std::string file_;
  long line_;
};

/// A configuration problem tied to a dotted key such as `train.epochs`.
class ConfigError : public Error {
 public:
  ConfigError(std::string key, const std::string& msg)
      : Error("config key '" + key + "': " + msg), key_(std::move(key)) {}
  const std::string& key() const { return key_; }

 private:
  std::string key_;
};

/// Training stopped by SIGINT / SIGTERM after saving what resumes it; the
/// command exits with 128 + signal, as a shell expects of an interrupt.
class Interrupted : public Error {
 public:
  Interrupted(int signal, const std::string& msg) : Error(msg), signal_(signal) {}
  int signal() const { return signal_; }
  int exit_code() const { return 128 + signal_; }

 private:
  int signal_;
};

namespace detail {
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

}  // namespace omnidist

/// Throw omnidist::Error with a streamed message when `cond` is false.
#define OD_CHECK(cond, ...)                                                       \
  do {                                                                            \
    if (!(cond)) throw ::omnidist::Error(::omnidist::detail::concat(__VA_ARGS__)); \
  } while (0)
