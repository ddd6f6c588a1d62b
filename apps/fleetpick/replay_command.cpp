// `fleetpick replay`: a WMS stand-in. Reads a WMS orders CSV
// (docs/orders-csv.md) and submits each order to a running `fleetpick serve`
// through its API when the site clock reaches the order's release time
// (release_s counts from the site's start). Each submission carries an
// idempotency key made of --key-prefix and the order id, so a replay that is
// interrupted and started again creates nothing twice.
//
// It prints one line at the end: orders submitted, created, already present
// and refused, and how late against their release the submissions were
// (site time), so a user sees whether the server kept up; the same line, as
// far as it got, when interrupted (SIGINT/SIGTERM: exit 128 + signal), and
// progress on stderr meanwhile (progress.h). A token the server does not
// accept (401) or whose role may not submit (403) stops it at the first
// answer, exit 1: every other order would be refused the same way. With --lead, each
// order goes that much before its release, carrying release_at: the server
// holds it and starts it at its release time exactly, so a loaded client or
// network costs nothing as long as it is less late than the lead.
#include <fmt/format.h>
#include <httplib.h>
#include <netdb.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "fleetpick/orders/stream.h"
#include "fleetpick/server/json_io.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/site/layout.h"
#include "progress.h"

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

// Why a connection to `url` (http://host[:port]...) fails: httplib only says
// Error::Connection, so connect once more and read the socket's error.
std::string connect_failure(const std::string& url) {
  std::string rest = url;
  std::string port = "80";
  if (const size_t scheme = rest.find("://"); scheme != std::string::npos) {
    if (rest.compare(0, scheme, "https") == 0) port = "443";
    rest = rest.substr(scheme + 3);
  }
  rest = rest.substr(0, rest.find('/'));
  std::string host = rest;
  if (const size_t colon = rest.rfind(':');
      colon != std::string::npos && rest.find(']', colon) == std::string::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int rc = getaddrinfo(host.c_str(), port.c_str(), &hints, &found); rc != 0)
    return fmt::format("cannot resolve host '{}': {}", host, gai_strerror(rc));
  const int fd = socket(found->ai_family, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  int error_number = fd < 0 ? errno : 0;
  if (fd >= 0) {
    if (connect(fd, found->ai_addr, found->ai_addrlen) != 0) {
      error_number = errno;
      if (error_number == EINPROGRESS) {
        pollfd p{fd, POLLOUT, 0};
        if (poll(&p, 1, 5000) == 1) {
          socklen_t len = sizeof error_number;
          getsockopt(fd, SOL_SOCKET, SO_ERROR, &error_number, &len);
        } else {
          error_number = ETIMEDOUT;
        }
      }
    }
    close(fd);
  }
  freeaddrinfo(found);
  if (error_number == ECONNREFUSED)
    return "connection refused (is `fleetpick serve` running there?)";
  return error_number != 0 ? fmt::format("cannot connect: {}", std::strerror(error_number))
                           : "cannot connect";
}

// Why a request got no answer.
std::string transport_error(httplib::Error error, const std::string& url) {
  if (error == httplib::Error::Connection) return connect_failure(url);
  if (error == httplib::Error::ConnectionTimeout) return "no answer to the connection in 5 s";
  return httplib::to_string(error);
}

// What to tell the user about a 401 or 403 answer; "" for any other status.
std::string auth_refusal(int status, std::string_view action) {
  if (status == 401) return "the server does not accept the token (--token or FLEETPICK_TOKEN)";
  if (status == 403)
    return fmt::format("the token's role may not {}: give a wms or admin token", action);
  return {};
}

Result<SiteClockReading> read_site_clock(httplib::Client& client, const std::string& base_url,
                                         const httplib::Headers& auth) {
  auto res = client.Get("/v1/site", auth);
  if (!res)
    return Error{
        fmt::format("GET {}/v1/site: {}", base_url, transport_error(res.error(), base_url))};
  if (res->status != 200) {
    const std::string why = auth_refusal(res->status, "read the site");
    return Error{fmt::format("GET {}/v1/site: HTTP {}: {}{}", base_url, res->status,
                             why.empty() ? "" : why + ": ", res->body)};
  }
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
      exit_code.value = usage_error("--token: expected a wms token (or set FLEETPICK_TOKEN)");
      return;
    }
    const auto lead = sim::parse_duration(o->lead);
    if (!lead || *lead < Millis{0}) {
      exit_code.value =
          usage_error(fmt::format("--lead: expected a duration like 0s or 60s, got '{}'", o->lead));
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
    httplib::Client client(o->url);
    if (!client.is_valid()) {
      exit_code.value =
          usage_error(fmt::format("--url: expected http://host:port, got '{}'", o->url));
      return;
    }
    std::string base_url = o->url;
    while (!base_url.empty() && base_url.back() == '/') base_url.pop_back();
    client.set_connection_timeout(5, 0);
    client.set_read_timeout(30, 0);
    client.set_keep_alive(true);
    client.set_tcp_nodelay(true);
    // SIGINT/SIGTERM are taken here, not by the handler that exits at once:
    // the replay stops between two orders and says how far it got.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
    // Waits up to `wait` for a stop signal; its number, or 0.
    const auto stop_signal_within = [&stop_signals](std::chrono::nanoseconds wait) {
      const auto secs = std::chrono::duration_cast<std::chrono::seconds>(wait);
      const timespec ts{static_cast<time_t>(secs.count()),
                        static_cast<long>((wait - secs).count())};
      for (;;) {
        const int sig = sigtimedwait(&stop_signals, nullptr, &ts);
        if (sig > 0) return sig;
        if (errno != EINTR) return 0;  // EAGAIN: the time is up
      }
    };
    const httplib::Headers auth{{"Authorization", "Bearer " + token}};
    auto clock = read_site_clock(client, base_url, auth);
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
    const size_t total = orders->size();
    // The summary line, for the orders submitted so far.
    const auto summary = [&](std::string_view how) {
      std::sort(late.begin(), late.end());
      const Millis p99 =
          late.empty() ? Millis{0} : late[std::min(late.size() - 1, (late.size() * 99) / 100)];
      return fmt::format(
          "replay: {}{} orders: {} created, {} already present, {} refused; submitted after their "
          "release by p99 {} ms site time\n",
          how,
          late.size() == total ? fmt::format("{}", total)
                               : fmt::format("{} of {}", late.size(), total),
          created, existing, refused, p99.count());
    };
    int stopped_by = 0;
    {
      Progress progress("replaying", [&](double) {
        return fmt::format("{} of {} orders: {} created, {} already present, {} refused",
                           late.size(), total, created, existing, refused);
      });
      for (size_t i = 0; i < total && stopped_by == 0; ++i) {
        const Order& order = (*orders)[i];
        if (i % 100 == 0) {
          if (auto again = read_site_clock(client, base_url, auth)) {
            reading = *again;
            read_at = std::chrono::steady_clock::now();
          }
        }
        const Millis ahead = order.release - *lead - site_now();
        // Waiting for the site clock (not for a result): the WMS releases
        // orders at their times; a stop signal ends the wait.
        stopped_by = stop_signal_within(
            ahead > Millis{0} ? std::chrono::nanoseconds(static_cast<int64_t>(
                                    static_cast<double>(ahead.count()) * 1e6 / reading.speed))
                              : std::chrono::nanoseconds{0});
        if (stopped_by != 0) break;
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
        if (!res) {
          std::cout << summary("stopped after ");
          exit_code.value =
              fail(fmt::format("POST {}/v1/orders (order '{}'): {}", base_url, order.external_id,
                               transport_error(res.error(), base_url)));
          return;
        }
        late.push_back(std::max(Millis{0}, site_now() - order.release));
        if (res->status == 201) {
          ++created;
        } else if (res->status == 200) {
          ++existing;
        } else if (const std::string why = auth_refusal(res->status, "submit orders");
                   !why.empty()) {
          // Every other order would get the same answer.
          ++refused;
          std::cout << summary("stopped after ");
          exit_code.value =
              fail(fmt::format("POST {}/v1/orders (order '{}'): HTTP {}: {}: {}", base_url,
                               order.external_id, res->status, why, res->body));
          return;
        } else {
          ++refused;
          std::cerr << fmt::format("order '{}': HTTP {}: {}\n", order.external_id, res->status,
                                   res->body);
        }
        progress.update(static_cast<double>(i + 1) / static_cast<double>(total));
        if (stopped_by == 0) stopped_by = stop_signal_within(std::chrono::nanoseconds{0});
      }
    }
    if (stopped_by != 0) {
      std::cout << summary("interrupted after ") << std::flush;
      std::cerr << "fleetpick: interrupted\n";
      exit_code.value = 128 + stopped_by;
      return;
    }
    std::cout << summary("");
    if (refused > 0) exit_code.value = 1;
  });
}

}  // namespace fleetpick::cli
