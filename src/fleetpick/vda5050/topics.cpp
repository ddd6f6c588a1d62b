#include "fleetpick/vda5050/topics.h"

#include <fmt/format.h>

#include <ctime>
#include <utility>
#include <vector>

#include "fleetpick/vda5050/codec.h"

namespace fleetpick::vda5050 {

namespace {
constexpr std::array<std::string_view, kTopicCount> kTopicNames = {
    "order", "instantActions", "state", "visualization", "connection", "factsheet"};
}  // namespace

std::string_view to_string(Topic topic) { return kTopicNames[static_cast<int>(topic)]; }

Result<Topic> parse_topic_name(std::string_view name) {
  for (int i = 0; i < kTopicCount; ++i) {
    if (kTopicNames[i] == name) return static_cast<Topic>(i);
  }
  return Error{
      fmt::format("topic '{}': expected order, instantActions, state, visualization, connection or "
                  "factsheet",
                  name)};
}

std::string topic_string(const TopicAddress& a) {
  return fmt::format("{}/{}/{}/{}/{}", a.interface_name, a.major_version, a.manufacturer,
                     a.serial_number, to_string(a.topic));
}

Result<TopicAddress> parse_topic(std::string_view topic) {
  std::vector<std::string_view> levels;
  size_t from = 0;
  while (true) {
    const size_t slash = topic.find('/', from);
    levels.push_back(topic.substr(from, slash == std::string_view::npos ? slash : slash - from));
    if (slash == std::string_view::npos) break;
    from = slash + 1;
  }
  if (levels.size() != 5)
    return Error{fmt::format(
        "MQTT topic '{}': expected 5 levels interface/majorVersion/manufacturer/serialNumber/"
        "topic, got {}",
        topic, levels.size())};
  for (size_t i = 0; i < 4; ++i) {
    if (levels[i].empty())
      return Error{fmt::format("MQTT topic '{}': level {} is empty", topic, i + 1)};
  }
  auto kind = parse_topic_name(levels[4]);
  if (!kind) return Error{fmt::format("MQTT topic '{}': {}", topic, kind.error().message)};
  TopicAddress a;
  a.interface_name = std::string(levels[0]);
  a.major_version = std::string(levels[1]);
  a.manufacturer = std::string(levels[2]);
  a.serial_number = std::string(levels[3]);
  a.topic = *kind;
  return a;
}

std::string topic_filter(Topic topic, std::string_view manufacturer,
                         std::string_view interface_name, std::string_view major_version) {
  return fmt::format("{}/{}/{}/+/{}", interface_name, major_version, manufacturer,
                     to_string(topic));
}

Status check_topic_level(std::string_view what, std::string_view value) {
  if (value.empty()) return Error{fmt::format("{}: expected a non-empty name", what)};
  for (char ch : value) {
    const bool ok = (ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '.' || ch == ':' || ch == '-';
    if (!ok)
      return Error{fmt::format(
          "{} '{}': character '{}' is not allowed (expected A-Z a-z 0-9 _ . : -, VDA 5050 6.3)",
          what, value, ch)};
  }
  return Status::Ok();
}

Delivery delivery_for(Topic topic) {
  switch (topic) {
    case Topic::kConnection:
      return {1, true};
    case Topic::kFactsheet:
      return {0, true};
    default:
      return {0, false};
  }
}

std::string iso8601_utc(std::chrono::system_clock::time_point t) {
  using namespace std::chrono;
  const auto ms = duration_cast<milliseconds>(t.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms >= 0 ? ms / 1000 : (ms - 999) / 1000);
  const int64_t frac = ms - static_cast<int64_t>(secs) * 1000;
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, frac);
}

WallClock system_wall_clock() {
  return [] { return std::chrono::system_clock::now(); };
}

HeaderStamper::HeaderStamper(std::string manufacturer, std::string serial_number,
                             ProtocolVersion version, WallClock clock)
    : manufacturer_(std::move(manufacturer)),
      serial_number_(std::move(serial_number)),
      version_(version),
      clock_(std::move(clock)) {}

Header HeaderStamper::next(Topic topic) {
  Header h;
  h.header_id = next_id_[static_cast<int>(topic)]++;
  h.timestamp = iso8601_utc(clock_());
  h.version = std::string(version_string(version_));
  h.manufacturer = manufacturer_;
  h.serial_number = serial_number_;
  return h;
}

}  // namespace fleetpick::vda5050
