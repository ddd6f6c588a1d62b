// The HTTP layer's Prometheus metrics (text exposition format 0.0.4):
//   fleetpick_http_requests_total{method,route,status}          counter
//   fleetpick_http_request_duration_seconds{method,route}       histogram
//     (from routing to the reply; streams are not timed)
//   fleetpick_http_event_streams                                gauge
//   fleetpick_http_undeclared_responses_total                   counter
// and the service's gauges (SiteService::gauges()), each as a gauge. route is
// the OpenAPI path template ("/v1/orders/{order_id}"), never the raw path,
// so that label values stay few; requests that match no route count as
// route="unmatched".
//
// Thread safety: every member may be called concurrently.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

// Bucket upper bounds in microseconds (0.25 ms .. 2.5 s), then +Inf.
inline constexpr std::array<int64_t, 12> kLatencyBucketsUs = {
    250, 500, 1000, 2500, 5000, 10'000, 25'000, 50'000, 100'000, 250'000, 1'000'000, 2'500'000};

class HttpMetrics {
 public:
  // latency: nullopt for streams and requests that never reached routing.
  void record(std::string_view method, std::string_view route, int status,
              std::optional<std::chrono::microseconds> latency);
  void count_undeclared();
  uint64_t undeclared() const;
  uint64_t requests(std::string_view method, std::string_view route, int status) const;

  // The whole exposition; gauges whose names are not valid Prometheus names
  // are left out (and named in `skipped`).
  std::string render(const std::vector<Gauge>& service_gauges, int event_streams,
                     std::vector<std::string>* skipped = nullptr) const;

 private:
  struct Histogram {
    std::array<uint64_t, kLatencyBucketsUs.size() + 1> buckets{};  // last: +Inf
    int64_t sum_us = 0;
    uint64_t count = 0;
  };
  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::map<std::pair<std::string, std::string>, Histogram> latency_;
  uint64_t undeclared_ = 0;
};

// Prometheus label value escaping: \ " and newline.
std::string prometheus_escape(std::string_view value);
bool valid_metric_name(std::string_view name);
bool valid_label_name(std::string_view name);

}  // namespace fleetpick::server
