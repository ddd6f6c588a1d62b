// `fleetpick replay`: a WMS stand-in. Reads a WMS orders CSV
// (docs/orders-csv.md) and submits each order to a running `fleetpick serve`
// through its API when the site clock reaches the order's release time
// (release_s counts from the site's start). Each submission carries an
// idempotency key made of --key-prefix and the order id, so a replay that is
// interrupted and started again creates nothing twice.
//
// It prints one line at the end: orders submitted, created, already present
// and refused, and how late against their release the submissions were
// (site time), so a user sees whether the server kept up. With --lead, each
// order goes that much before its release, carrying release_at: the server
// holds it and starts it at its release time exactly, so a loaded client or
// network costs nothing as long as it is less late than the lead.
#include <fmt/format.h>
#include <httplib.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "commands.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/server/json_io.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/site/layout.h"

namespace fleetpick::cli {
namespace {

using json = nlohmann::json;

int fail(const std::string& message) {
  std::cerr << "error: " << message << "\n";
  return 1;
}

struct SiteClockReading {
  Millis started_at{0};  // epoch ms of site time 0
  Millis now{0};         // epoch ms on the site clock
  double speed = 1.0;
};

Result<SiteClockReading> read_site_clock(httplib::Client& client, const httplib::Headers& auth) {
  auto res = client.Get("/v1/site", auth);
  if (!res) return Error{fmt::format("GET /v1/site: {}", httplib::to_string(res.error()))};
  if (res->status != 200)
    return Error{fmt::format("GET /v1/site: HTTP {}: {}", res->status, res->body)};
  const json site = json::parse(res->body, nullptr, false);
  if (site.is_discarded() || !site.contains("now") || !site.contains("started_at") ||
      !site.contains("speed"))
    return Error{"GET /v1/site: expected an object with now, started_at and speed"};
  auto now = server::parse_timestamp(site["now"].get<std::string>());
  auto started = server::parse_timestamp(site["started_at"].get<std::string>());
  if (!now || !started) return Error{"GET /v1/site: unreadable timestamps"};
  return SiteClockReading{*started, *now, site["speed"].get<double>()};
}

}  // namespace

void add_replay_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "replay", "Submit a WMS orders CSV to a running `fleetpick serve` at the release times");
  struct Options {
    std::string url;
    std::string token;
    std::string orders;
    std::string scenario_file;
    std::vector<std::string> sets;
    std::string key_prefix = "replay";
    std::string lead = "0s";
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--url", o->url, "The server, e.g. http://127.0.0.1:8080")->required();
  cmd->add_option("--token", o->token, "A wms or admin token (else FLEETPICK_TOKEN)");
  cmd->add_option("--orders", o->orders, "Orders CSV (docs/orders-csv.md)")->required();
  cmd->add_option("--scenario", o->scenario_file,
                  "The server's scenario, whose slotting the CSV's SKUs are checked against");
  cmd->add_option("--set", o->sets, "Override a scenario key (repeatable)");
  cmd->add_option("--key-prefix", o->key_prefix, "Idempotency key prefix")->capture_default_str();
  cmd->add_option("--lead", o->lead,
                  "Submit each order this much site time before its release, with release_at: "
                  "the server holds it and starts it at its release time exactly")
      ->capture_default_str();
  cmd->callback([o, &exit_code] {
    std::string token = o->token;
    if (token.empty())
      if (const char* env = std::getenv("FLEETPICK_TOKEN")) token = env;
    if (token.empty()) {
      exit_code.value = fail("--token: expected a wms token (or set FLEETPICK_TOKEN)");
      return;
    }
    auto scenario = sim::resolve_scenario(o->scenario_file, o->sets);
    if (!scenario) {
      exit_code.value = fail(scenario.error().message);
      return;
    }
    auto warehouse = load_site_warehouse(scenario->layout);
    if (!warehouse) {
      exit_code.value = fail(warehouse.error().message);
      return;
    }
    auto orders = read_orders_csv(o->orders, *warehouse);
    if (!orders) {
      exit_code.value = fail(orders.error().message);
      return;
    }
    const auto lead = sim::parse_duration(o->lead);
    if (!lead || *lead < Millis{0}) {
      exit_code.value =
          fail(fmt::format("--lead: expected a duration like 0s or 60s, got '{}'", o->lead));
      return;
    }
    httplib::Client client(o->url);
    if (!client.is_valid()) {
      exit_code.value = fail(fmt::format("--url: expected http://host:port, got '{}'", o->url));
      return;
    }
    client.set_connection_timeout(5, 0);
    client.set_read_timeout(30, 0);
    client.set_keep_alive(true);
    client.set_tcp_nodelay(true);
    const httplib::Headers auth{{"Authorization", "Bearer " + token}};
    auto clock = read_site_clock(client, auth);
    if (!clock) {
      exit_code.value = fail(clock.error().message);
      return;
    }
    // Site time advances `speed` ms per wall ms; re-read the clock now and
    // then so that drift does not add up.
    auto reading = *clock;
    auto read_at = std::chrono::steady_clock::now();
    auto site_now = [&] {
      const auto wall = std::chrono::duration_cast<std::chrono::milliseconds>(
          std::chrono::steady_clock::now() - read_at);
      return reading.now - reading.started_at +
             Millis{static_cast<int64_t>(static_cast<double>(wall.count()) * reading.speed)};
    };
    int64_t created = 0, existing = 0, refused = 0;
    std::vector<Millis> late;
    for (size_t i = 0; i < orders->size(); ++i) {
      const Order& order = (*orders)[i];
      if (i % 100 == 0) {
        if (auto again = read_site_clock(client, auth)) {
          reading = *again;
          read_at = std::chrono::steady_clock::now();
        }
      }
      const Millis ahead = order.release - *lead - site_now();
      if (ahead > Millis{0})
        // Waiting for the site clock (not for a result): the WMS releases
        // orders at their times.
        std::this_thread::sleep_for(std::chrono::microseconds(
            static_cast<int64_t>(static_cast<double>(ahead.count()) * 1000.0 / reading.speed)));
      json lines = json::array();
      for (const OrderLine& line : order.lines)
        lines.push_back({{"sku", line.sku},
                         {"quantity", line.quantity},
                         {"function", std::string(to_string(line.function))}});
      json body = {{"external_id", order.external_id},
                   {"priority", order.priority},
                   {"lines", std::move(lines)}};
      if (order.due > Millis{0})
        body["due"] = server::format_timestamp(reading.started_at + order.due);
      if (*lead > Millis{0})
        body["release_at"] = server::format_timestamp(reading.started_at + order.release);
      httplib::Headers headers = auth;
      headers.emplace("Idempotency-Key", o->key_prefix + "-" + order.external_id);
      auto res = client.Post("/v1/orders", headers, body.dump(), "application/json");
      late.push_back(std::max(Millis{0}, site_now() - order.release));
      if (!res) {
        exit_code.value = fail(fmt::format("POST /v1/orders (order '{}'): {}", order.external_id,
                                           httplib::to_string(res.error())));
        return;
      }
      if (res->status == 201) {
        ++created;
      } else if (res->status == 200) {
        ++existing;
      } else {
        ++refused;
        std::cerr << fmt::format("order '{}': HTTP {}: {}\n", order.external_id, res->status,
                                 res->body);
      }
    }
    std::sort(late.begin(), late.end());
    const Millis p99 =
        late.empty() ? Millis{0}
                     : late[(late.size() * 99) / 100 == late.size() ? late.size() - 1
                                                                    : (late.size() * 99) / 100];
    std::cout << fmt::format(
        "replay: {} orders: {} created, {} already present, {} refused; submitted after their "
        "release by p99 {} ms site time\n",
        orders->size(), created, existing, refused, p99.count());
    if (refused > 0) exit_code.value = 1;
  });
}

}  // namespace fleetpick::cli
