// MQTT topics, delivery and headers of VDA 5050 (2.1.0 sections 6.2-6.4).
//
//   interfaceName/majorVersion/manufacturer/serialNumber/topic
//   e.g. uagv/v2/acme/amr-007/order
//
// QoS and retain follow the spec: `connection` is QoS 1 and retained (its
// last will too, 6.14); `factsheet` is retained (6.15); `order`,
// `instantActions`, `state`, `factsheet` and `visualization` use QoS 0
// (6.2: "to reduce the communication overhead").
//
// headerId is per topic and incremented by 1 with each sent message (6.4):
// HeaderStamper keeps one counter per topic for one vehicle (or for the
// master's view of one vehicle) and stamps the ISO 8601 UTC timestamp with
// milliseconds from an injected clock, so tests are deterministic.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "fleetpick/core/result.h"
#include "fleetpick/vda5050/messages.h"

namespace fleetpick::vda5050 {

enum class Topic { kOrder, kInstantActions, kState, kVisualization, kConnection, kFactsheet };
inline constexpr int kTopicCount = 6;

std::string_view to_string(Topic topic);  // "order", "instantActions", ...
Result<Topic> parse_topic_name(std::string_view name);

struct TopicAddress {
  std::string interface_name = "uagv";
  std::string major_version = "v2";
  std::string manufacturer;
  std::string serial_number;
  Topic topic = Topic::kState;
};

std::string topic_string(const TopicAddress& address);
// An Error naming the level that does not fit (5 levels, a known topic).
Result<TopicAddress> parse_topic(std::string_view topic);
// The subscription filter for `topic` of every vehicle of every
// manufacturer ("uagv/v2/+/+/state"), or of one manufacturer.
std::string topic_filter(Topic topic, std::string_view manufacturer = "+",
                         std::string_view interface_name = "uagv",
                         std::string_view major_version = "v2");

// 6.3: a serial number is made of A-Z a-z 0-9 _ . : - (no '/', no '$');
// the same rule is applied to manufacturers, since both are topic levels.
Status check_topic_level(std::string_view what, std::string_view value);

struct Delivery {
  int qos = 0;
  bool retain = false;
};
Delivery delivery_for(Topic topic);

// "YYYY-MM-DDTHH:MM:SS.mmmZ"
std::string iso8601_utc(std::chrono::system_clock::time_point t);

using WallClock = std::function<std::chrono::system_clock::time_point()>;
WallClock system_wall_clock();

class HeaderStamper {
 public:
  HeaderStamper(std::string manufacturer, std::string serial_number, ProtocolVersion version,
                WallClock clock);
  // The next header for `topic`: headerId 0, 1, 2, ... per topic.
  Header next(Topic topic);
  uint32_t peek(Topic topic) const { return next_id_[static_cast<int>(topic)]; }

 private:
  std::string manufacturer_;
  std::string serial_number_;
  ProtocolVersion version_;
  WallClock clock_;
  std::array<uint32_t, kTopicCount> next_id_{};
};

}  // namespace fleetpick::vda5050
