#include "fleetpick/server/log.h"

#include <fmt/format.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>

#include <algorithm>
#include <cmath>

namespace fleetpick::server {

std::string log_value(std::string_view value) {
  const bool plain = !value.empty() && std::all_of(value.begin(), value.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u > 0x20 && u != 0x7F && c != '"' && c != '=' && c != '\\';
  });
  if (plain) return std::string(value);
  std::string out = "\"";
  for (const char c : value) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7F) {
      out += fmt::format("\\u{:04x}", u);
    } else {
      out += c;
    }
  }
  out += '"';
  return out;
}

LogLine::LogLine(std::string_view event) : text_("event=" + log_value(event)) {}

LogLine& LogLine::kv(std::string_view key, std::string_view value) {
  text_ += fmt::format(" {}={}", key, log_value(value));
  return *this;
}

LogLine& LogLine::kv(std::string_view key, int64_t value) {
  text_ += fmt::format(" {}={}", key, value);
  return *this;
}

LogLine& LogLine::kv(std::string_view key, uint64_t value) {
  text_ += fmt::format(" {}={}", key, value);
  return *this;
}

LogLine& LogLine::kv(std::string_view key, double value) {
  if (std::isnan(value)) {
    text_ += fmt::format(" {}=nan", key);
  } else if (std::isinf(value)) {
    text_ += fmt::format(" {}={}", key, value > 0 ? "inf" : "-inf");
  } else {
    text_ += fmt::format(" {}={:.6g}", key, value);
  }
  return *this;
}

LogLine& LogLine::kv(std::string_view key, bool value) {
  text_ += fmt::format(" {}={}", key, value ? "true" : "false");
  return *this;
}

void apply_log_format(spdlog::logger& logger) {
  logger.set_formatter(std::make_unique<spdlog::pattern_formatter>("%Y-%m-%dT%H:%M:%S.%eZ %l %v",
                                                                   spdlog::pattern_time_type::utc));
}

std::shared_ptr<spdlog::logger> make_stderr_logger(const std::string& name) {
  auto logger =
      std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::stderr_sink_mt>());
  apply_log_format(*logger);
  return logger;
}

}  // namespace fleetpick::server
