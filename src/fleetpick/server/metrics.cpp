#include "fleetpick/server/metrics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace fleetpick::server {

namespace {

bool name_char(char c, bool first, bool colon_ok) {
  if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_') return true;
  if (colon_ok && c == ':') return true;
  return !first && c >= '0' && c <= '9';
}

bool valid_name(std::string_view name, bool colon_ok) {
  if (name.empty()) return false;
  for (size_t i = 0; i < name.size(); ++i) {
    if (!name_char(name[i], i == 0, colon_ok)) return false;
  }
  return true;
}

std::string number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  return fmt::format("{}", v);
}

}  // namespace

std::string prometheus_escape(std::string_view value) {
  std::string out;
  for (const char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

bool valid_metric_name(std::string_view name) { return valid_name(name, true); }
bool valid_label_name(std::string_view name) {
  return valid_name(name, false) && name.substr(0, 2) != "__";
}

void HttpMetrics::record(std::string_view method, std::string_view route, int status,
                         std::optional<std::chrono::microseconds> latency) {
  std::lock_guard lock(mu_);
  ++requests_[{std::string(method), std::string(route), status}];
  if (!latency) return;
  Histogram& h = latency_[{std::string(method), std::string(route)}];
  const int64_t us = latency->count();
  size_t bucket = 0;
  while (bucket < kLatencyBucketsUs.size() && us > kLatencyBucketsUs[bucket]) ++bucket;
  ++h.buckets[bucket];
  h.sum_us += us;
  ++h.count;
}

void HttpMetrics::count_undeclared() {
  std::lock_guard lock(mu_);
  ++undeclared_;
}

uint64_t HttpMetrics::undeclared() const {
  std::lock_guard lock(mu_);
  return undeclared_;
}

uint64_t HttpMetrics::requests(std::string_view method, std::string_view route, int status) const {
  std::lock_guard lock(mu_);
  const auto it = requests_.find({std::string(method), std::string(route), status});
  return it == requests_.end() ? 0 : it->second;
}

std::string HttpMetrics::render(const std::vector<Gauge>& service_gauges, int event_streams,
                                std::vector<std::string>* skipped) const {
  std::string out;
  {
    std::lock_guard lock(mu_);
    out +=
        "# HELP fleetpick_http_requests_total HTTP requests by method, route template and "
        "status.\n"
        "# TYPE fleetpick_http_requests_total counter\n";
    for (const auto& [key, count] : requests_) {
      const auto& [method, route, status] = key;
      out += fmt::format(
          "fleetpick_http_requests_total{{method=\"{}\",route=\"{}\",status=\"{}\"}} {}\n",
          prometheus_escape(method), prometheus_escape(route), status, count);
    }
    out +=
        "# HELP fleetpick_http_request_duration_seconds Time from routing to the reply, by "
        "method and route template (event streams are not timed).\n"
        "# TYPE fleetpick_http_request_duration_seconds histogram\n";
    for (const auto& [key, h] : latency_) {
      const std::string labels =
          fmt::format("method=\"{}\",route=\"{}\"", prometheus_escape(key.first),
                      prometheus_escape(key.second));
      uint64_t cumulative = 0;
      for (size_t i = 0; i < h.buckets.size(); ++i) {
        cumulative += h.buckets[i];
        const std::string le = i < kLatencyBucketsUs.size()
                                   ? number(static_cast<double>(kLatencyBucketsUs[i]) / 1e6)
                                   : std::string("+Inf");
        out += fmt::format("fleetpick_http_request_duration_seconds_bucket{{{},le=\"{}\"}} {}\n",
                           labels, le, cumulative);
      }
      out += fmt::format("fleetpick_http_request_duration_seconds_sum{{{}}} {}\n", labels,
                         number(static_cast<double>(h.sum_us) / 1e6));
      out +=
          fmt::format("fleetpick_http_request_duration_seconds_count{{{}}} {}\n", labels, h.count);
    }
    out += fmt::format(
        "# HELP fleetpick_http_undeclared_responses_total Responses whose status the route does "
        "not document (replaced by 500); should stay 0.\n"
        "# TYPE fleetpick_http_undeclared_responses_total counter\n"
        "fleetpick_http_undeclared_responses_total {}\n",
        undeclared_);
  }
  out += fmt::format(
      "# HELP fleetpick_http_event_streams Open event streams (GET /v1/events).\n"
      "# TYPE fleetpick_http_event_streams gauge\n"
      "fleetpick_http_event_streams {}\n",
      event_streams);
  // One HELP/TYPE per name, even if the service lists a name for several
  // label sets; they are grouped in first-seen order.
  std::vector<std::string> names;
  for (const Gauge& g : service_gauges) {
    bool ok = valid_metric_name(g.name);
    for (const auto& label : g.labels) ok = ok && valid_label_name(label.first);
    if (!ok) {
      if (skipped) skipped->push_back(g.name);
      continue;
    }
    if (std::find(names.begin(), names.end(), g.name) == names.end()) names.push_back(g.name);
  }
  for (const std::string& name : names) {
    bool header = false;
    for (const Gauge& g : service_gauges) {
      if (g.name != name) continue;
      bool ok = true;
      for (const auto& label : g.labels) ok = ok && valid_label_name(label.first);
      if (!ok) continue;
      if (!header) {
        std::string help = g.help;
        std::replace(help.begin(), help.end(), '\n', ' ');
        // Prometheus's naming rule: a _total is a counter (rate() expects
        // one), whatever the service calls its list.
        out += fmt::format("# HELP {} {}\n# TYPE {} {}\n", name, help, name,
                           name.ends_with("_total") ? "counter" : "gauge");
        header = true;
      }
      std::string labels;
      for (const auto& [k, v] : g.labels) {
        labels += fmt::format("{}{}=\"{}\"", labels.empty() ? "" : ",", k, prometheus_escape(v));
      }
      out += labels.empty() ? fmt::format("{} {}\n", name, number(g.value))
                            : fmt::format("{}{{{}}} {}\n", name, labels, number(g.value));
    }
  }
  return out;
}

}  // namespace fleetpick::server
