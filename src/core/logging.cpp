#include "omnidist/core/logging.hpp"

#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "omnidist/core/error.hpp"

namespace omnidist {

namespace {
std::shared_ptr<spdlog::logger>& logger_ref() {
  static std::shared_ptr<spdlog::logger> l;
  return l;
}
}  // namespace

void setup_logging(const std::string& level) {
  auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off")
    throw Error("unknown log level '" + level + "' (trace|debug|info|warn|error|off)");
  auto& l = logger_ref();
  if (!l) {
    auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    l = std::make_shared<spdlog::logger>("omnidist", console);
    l->set_pattern("%^[%H:%M:%S %L]%$ %v");
    spdlog::set_default_logger(l);
  }
  l->set_level(lvl);
}

void add_log_file(const std::string& path) {
  if (!logger_ref()) setup_logging("info");
  auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, false);
  sink->set_pattern("[%Y-%m-%d %H:%M:%S.%e %l] %v");
  sink->set_level(spdlog::level::info);
  logger_ref()->sinks().push_back(sink);
}

void remove_log_files() {
  auto& l = logger_ref();
  if (!l) return;
  auto& sinks = l->sinks();
  sinks.erase(std::remove_if(sinks.begin(), sinks.end(),
                             [](auto& s) {
                               return std::dynamic_pointer_cast<spdlog::sinks::basic_file_sink_mt>(s) != nullptr;
                             }),
              sinks.end());
}

}  // namespace omnidist
