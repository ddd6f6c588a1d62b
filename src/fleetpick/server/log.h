// Structured logs: one line per event, as key=value pairs after a fixed
// prefix (time in UTC, level), e.g.
//   2025-06-01T08:00:00.123Z info event=request method=POST
//   route=/v1/orders status=201 us=412 role=wms caller=wms-main
// Values with spaces, quotes, '=' or control characters are quoted with
// JSON escapes, so every line splits unambiguously on unquoted spaces.
// Nothing secret is ever a value here (auth.h: tokens are logged by name or
// fingerprint only).
//
// Thread safety: LogLine is a value; spdlog loggers are thread-safe (_mt).
#pragma once

#include <spdlog/spdlog.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace fleetpick::server {

class LogLine {
 public:
  explicit LogLine(std::string_view event);
  LogLine& kv(std::string_view key, std::string_view value);
  LogLine& kv(std::string_view key, const char* value) { return kv(key, std::string_view(value)); }
  LogLine& kv(std::string_view key, const std::string& value) {
    return kv(key, std::string_view(value));
  }
  LogLine& kv(std::string_view key, int64_t value);
  LogLine& kv(std::string_view key, uint64_t value);
  LogLine& kv(std::string_view key, int value) { return kv(key, static_cast<int64_t>(value)); }
  LogLine& kv(std::string_view key, uint32_t value) {
    return kv(key, static_cast<uint64_t>(value));
  }
  LogLine& kv(std::string_view key, double value);  // %.6g; non-finite as nan/inf
  LogLine& kv(std::string_view key, bool value);
  const std::string& str() const { return text_; }

 private:
  std::string text_;
};

// "value" quoted and escaped when it needs to be (see above), else as is.
std::string log_value(std::string_view value);

// The pattern every fleetpick logger uses: "%Y-%m-%dT%H:%M:%S.%eZ %l %v", UTC.
void apply_log_format(spdlog::logger& logger);

// A thread-safe logger writing to stderr in that format. spdlog's loggers
// are shared by design; the caller holds this one for the process.
std::shared_ptr<spdlog::logger> make_stderr_logger(const std::string& name);

}  // namespace fleetpick::server
