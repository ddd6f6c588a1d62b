// Runs tests/vda5050/validate.mjs (ajv, the official 2.1.0 schemas) over
// captured messages: one JSON line {"topic", "payload"} each.
#pragma once

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fleetpick/vda5050/mqtt_client.h"

namespace fleetpick::vda5050::testing {

struct Validation {
  int exit_code = -1;
  std::string output;  // "violation: ..." lines and the summary
};

inline Validation validate_messages(const std::vector<MqttMessage>& messages,
                                    const std::filesystem::path& scratch) {
  const auto file = scratch / "messages.jsonl";
  {
    std::ofstream out(file);
    for (const auto& m : messages) {
      nlohmann::json line = {{"topic", m.topic}, {"payload", m.payload}};
      out << line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    }
  }
  const std::string cmd = std::string("FLEETPICK_WEB_DIR='") + WEB_DIR + "' '" + NODE_BIN + "' '" +
                          VALIDATE_MJS + "' < '" + file.string() + "' 2>&1";
  Validation v;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return v;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) v.output.append(buf, n);
  const int status = ::pclose(p);
  v.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return v;
}

}  // namespace fleetpick::vda5050::testing
