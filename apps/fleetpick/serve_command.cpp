// `fleetpick serve`: the live order server. Parses options, opens the order
// store and the tokens, builds the site, then joins the live runtime
// (live/live_site.h) and the HTTP API (server/http_server.h). Prints
// "listening on http://HOST:PORT" on stdout once requests are accepted, so
// that scripts and tests can wait for that line. SIGINT/SIGTERM stop it
// cleanly (requests finish, the store is flushed); --duration stops it by
// itself after that much site time. --out writes the run's books in the
// format of `fleetpick simulate --out` (docs/output.md).
#include <fmt/format.h>
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <thread>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/live/live_site.h"
#include "fleetpick/live/site_clock.h"
#include "fleetpick/master/master.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/server/auth.h"
#include "fleetpick/server/http_server.h"
#include "fleetpick/server/log.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/store/pg_store.h"
#include "fleetpick/store/sqlite_store.h"
#include "fleetpick/vda5050/broker_config.h"
#include "fleetpick/vda5050/codec.h"
#include "output_paths.h"

namespace fleetpick::cli {
namespace {

int fail(const std::string& message) {
  std::cerr << "error: " << message << "\n";
  return 1;
}

// The --vda-* flags' values, parsed; a malformed one is a usage error,
// found before anything is read or written.
struct VdaFlags {
  std::string host;
  std::optional<int> port;  // none: the MQTT default
  vda5050::ProtocolVersion protocol;
  Millis state_timeout{0};
};

template <typename Options>
Result<VdaFlags> parse_vda_flags(const Options& o) {
  VdaFlags flags;
  const size_t colon = o.vda_broker.rfind(':');
  flags.host = colon == std::string::npos ? o.vda_broker : o.vda_broker.substr(0, colon);
  if (colon != std::string::npos) {
    const std::string port = o.vda_broker.substr(colon + 1);
    char* end = nullptr;
    const long value = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || value < 1 || value > 65535)
      return Error{fmt::format("--vda-broker {}: expected HOST:PORT", o.vda_broker)};
    flags.port = static_cast<int>(value);
  }
  auto version = vda5050::parse_version(o.vda_protocol);
  if (!version || (o.vda_protocol != "2.0.0" && o.vda_protocol != "2.1.0"))
    return Error{fmt::format("--vda-protocol {}: expected 2.0.0 or 2.1.0", o.vda_protocol)};
  flags.protocol = *version;
  auto timeout = sim::parse_duration(o.vda_state_timeout);
  if (!timeout || *timeout <= Millis{0})
    return Error{fmt::format("--vda-state-timeout: expected a positive duration like 5s, got '{}'",
                             o.vda_state_timeout)};
  flags.state_timeout = *timeout;
  return flags;
}

// The master's options from the parsed flags and the credentials file (bad
// input if it cannot be read or does not fit the scenario).
template <typename Options>
Result<master::MasterOptions> master_options(const Options& o, const VdaFlags& flags,
                                             const sim::Scenario& scenario) {
  master::MasterOptions m;
  m.mqtt.host = flags.host;
  if (flags.port) m.mqtt.port = *flags.port;
  m.mqtt.tls_ca_file = o.vda_tls_ca;
  const int robots = scenario.robots.count;
  if (!o.vda_credentials.empty()) {
    auto text = read_text_file(o.vda_credentials);
    if (!text) return Error{fmt::format("--vda-credentials: {}", text.error().message)};
    auto site_config = vda5050::parse_credentials_json(*text, o.vda_credentials);
    if (!site_config) return site_config.error();
    m.mqtt.username = site_config->master.username;
    m.mqtt.password = site_config->master.password;
    m.manufacturer = site_config->manufacturer;
    m.interface_name = site_config->interface_name;
    m.major_version = site_config->major_version;
    if (site_config->vehicles.size() < static_cast<size_t>(robots))
      return Error{
          fmt::format("--vda-credentials {}: {} vehicles, but the scenario's "
                      "robots.count is {}",
                      o.vda_credentials, site_config->vehicles.size(), robots)};
    for (int k = 0; k < robots; ++k)
      m.serials.push_back(site_config->vehicles[static_cast<size_t>(k)].serial_number);
  } else {
    m.serials = master::default_serials(robots, o.vda_serial_prefix);
  }
  if (!o.vda_manufacturer.empty()) m.manufacturer = o.vda_manufacturer;
  m.protocol = flags.protocol;
  m.map_id = o.vda_map_id;
  m.state_timeout = std::chrono::milliseconds{flags.state_timeout.count()};
  m.speed = o.speed;
  m.induction_s = scenario.induction.time_s;
  m.packing_s = scenario.packing.time_s;
  m.seed = scenario.seed;
  return m;
}

void log_master_summary(const master::Master& vda, spdlog::logger& logger) {
  const auto decision = vda.state_to_decision();
  const auto publish = vda.command_publish();
  const auto requeue = vda.requeue();
  uint64_t bad = 0;
  std::string reasons;
  for (const auto& [reason, n] : vda.bad_messages()) {
    bad += n;
    reasons += fmt::format("{}{}={}", reasons.empty() ? "" : ",", reason, n);
  }
  logger.info(
      "event=vda_summary received={} sent={} resent={} bad={} bad_reasons=\"{}\" "
      "state_to_decision_p50_ms={:.3f} state_to_decision_p99_ms={:.3f} decisions={} "
      "publish_p50_ms={:.3f} publish_p99_ms={:.3f} requeues={} requeue_max_ms={:.1f}",
      vda.messages_received(), vda.messages_sent(), vda.resent(), bad, reasons, decision.p50_ms,
      decision.p99_ms, decision.count, publish.p50_ms, publish.p99_ms, requeue.count,
      requeue.max_ms);
}

}  // namespace

void add_serve_command(CLI::App& app, ExitCode& exit_code) {
  auto* cmd = app.add_subcommand(
      "serve", "Run the live order server (HTTP API, simulated fleet by default; docs/server.md)");
  struct Options {
    std::string scenario_file;
    std::vector<std::string> sets;
    std::string host = "127.0.0.1";
    int port = 8080;
    double speed = 1.0;
    std::string robots = "sim";
    std::string pickers = "sim";
    std::string orders = "demo";
    std::string state_dir = "fleetpick-state";
    std::string db;
    std::string tokens;
    std::string duration;
    std::string out;
    size_t max_body = size_t{1} << 20;
    int http_threads = server::HttpLimits{}.worker_threads;
    int event_streams = server::HttpLimits{}.max_event_streams;
    size_t replay_events = server::EventHubLimits{}.replay_events;
    size_t replay_bytes = server::EventHubLimits{}.replay_bytes;
    int threads = 2;
    // --robots vda5050
    std::string vda_broker = "127.0.0.1:1883";
    std::string vda_credentials;
    std::string vda_manufacturer;
    std::string vda_serial_prefix = "amr";
    std::string vda_protocol = "2.1.0";
    std::string vda_map_id = "site";
    std::string vda_state_timeout = "5s";
    std::string vda_tls_ca;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--scenario", o->scenario_file,
                  "Scenario YAML: the site, fleet, pickers and policy (default: embedded)");
  cmd->add_option("--set", o->sets, "Override a scenario key (repeatable)");
  cmd->add_option("--host", o->host, "Address to listen on")->capture_default_str();
  cmd->add_option("--port", o->port, "Port (0: any free port)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  cmd->add_option("--speed", o->speed, "Site clock rate relative to the wall clock")
      ->capture_default_str();
  cmd->add_option("--robots", o->robots, "sim: a simulated fleet; vda5050: real robots over MQTT")
      ->check(CLI::IsMember({"sim", "vda5050"}))
      ->capture_default_str();
  cmd->add_option("--pickers", o->pickers,
                  "sim: simulated pickers; people: pickers use the picker API")
      ->check(CLI::IsMember({"sim", "people"}))
      ->capture_default_str();
  cmd->add_option("--orders", o->orders,
                  "demo: feed the scenario's order stream through the intake too; api: only "
                  "orders submitted to the API")
      ->check(CLI::IsMember({"demo", "api"}))
      ->capture_default_str();
  cmd->add_option("--state-dir", o->state_dir, "Folder for the order database and generated tokens")
      ->capture_default_str();
  cmd->add_option("--db", o->db,
                  "Order store: an SQLite file (default: STATE_DIR/orders.db), or a PostgreSQL "
                  "database as postgresql://USER@HOST:PORT/DBNAME (docs/server.md)");
  cmd->add_option("--tokens", o->tokens,
                  "Token file (YAML; docs/server.md). Else FLEETPICK_TOKENS, else "
                  "STATE_DIR/tokens.yaml, else generated there");
  cmd->add_option("--duration", o->duration,
                  "Stop by itself after this much site time, e.g. 1h (default: run until "
                  "stopped)");
  cmd->add_option("--out", o->out,
                  "At the end, write the run's books as `simulate --out` does (docs/output.md)");
  cmd->add_option("--max-body", o->max_body, "Largest request body in bytes (larger: 413)")
      ->capture_default_str();
  cmd->add_option("--http-threads", o->http_threads,
                  "HTTP worker threads: each open connection (an idle keep-alive one, an event "
                  "stream) holds one, so this is how many the clients may keep open at once")
      ->capture_default_str()
      ->check(CLI::Range(2, 1024));
  cmd->add_option("--event-streams", o->event_streams,
                  "Concurrent /v1/events streams (more get 503); below --http-threads")
      ->capture_default_str()
      ->check(CLI::Range(0, 1023));
  cmd->add_option("--replay-events", o->replay_events,
                  "Events kept for clients that reconnect to /v1/events (0: no replay)")
      ->capture_default_str()
      ->check(CLI::Range(size_t{0}, size_t{1'000'000}));
  cmd->add_option("--replay-bytes", o->replay_bytes,
                  "At most this many bytes of event data kept for them")
      ->capture_default_str()
      ->check(CLI::Range(size_t{0}, size_t{1} << 30));
  cmd->add_option("--threads", o->threads, "Threads for building the site")
      ->check(CLI::Range(1, 64));
  cmd->add_option("--vda-broker", o->vda_broker, "vda5050: MQTT broker HOST:PORT")
      ->capture_default_str();
  cmd->add_option("--vda-credentials", o->vda_credentials,
                  "vda5050: credentials.json of `fleetpick vda5050 broker-config` (the master's "
                  "login, the manufacturer and the robots' serials in scenario order)");
  cmd->add_option("--vda-manufacturer", o->vda_manufacturer,
                  "vda5050: manufacturer topic level (default: the credentials', else fleetpick)");
  cmd->add_option(
         "--vda-serial-prefix", o->vda_serial_prefix,
         "vda5050 without --vda-credentials: robot k is PREFIX-00k (as agv-sim names them)")
      ->capture_default_str();
  cmd->add_option("--vda-protocol", o->vda_protocol, "vda5050: protocol version, 2.1.0 or 2.0.0")
      ->capture_default_str();
  cmd->add_option("--vda-map-id", o->vda_map_id, "vda5050: the site's mapId in orders")
      ->capture_default_str();
  cmd->add_option("--vda-state-timeout", o->vda_state_timeout,
                  "vda5050: a robot whose state stops this long (wall time) is out of service")
      ->capture_default_str();
  cmd->add_option("--vda-tls-ca", o->vda_tls_ca,
                  "vda5050: CA file; turns on TLS to the broker (docs/vda5050.md)");
  cmd->callback([o, &exit_code] {
    // Signals go to a waiting thread, not to a handler: the server stops
    // cleanly instead of exiting mid-write.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    // Every flag is checked before anything is written (the state folder,
    // generated tokens, the store): a refused flag leaves no trace.
    if (o->event_streams >= o->http_threads) {
      exit_code.value = usage_error(fmt::format(
          "--event-streams {}: expected fewer than --http-threads ({}): each stream holds a "
          "worker thread, and requests need the rest",
          o->event_streams, o->http_threads));
      return;
    }
    live::LiveOptions options;
    if (!std::isfinite(o->speed) || o->speed < live::SiteClock::kMinSpeed ||
        o->speed > live::SiteClock::kMaxSpeed) {
      exit_code.value =
          usage_error(fmt::format("--speed {}: expected a factor from {} to {}", o->speed,
                                  live::SiteClock::kMinSpeed, live::SiteClock::kMaxSpeed));
      return;
    }
    options.speed = o->speed;
    // Event ids above every earlier run's: a client resuming with an id from
    // before a restart is told so (reason "restarted") rather than replayed
    // from the wrong place.
    options.hub.seq_base = server::run_seq_base(std::chrono::system_clock::now());
    options.hub.replay_events = o->replay_events;
    options.hub.replay_bytes = o->replay_bytes;
    options.pickers =
        o->pickers == "people" ? sim::PickerMode::kExternal : sim::PickerMode::kSimulated;
    options.demo_orders = o->orders == "demo";
    if (!o->duration.empty()) {
      auto d = sim::parse_duration(o->duration);
      if (!d || *d <= Millis{0}) {
        exit_code.value = usage_error(fmt::format(
            "--duration: expected a positive duration like 90s or 1h, got '{}'", o->duration));
        return;
      }
      options.duration = *d;
    }
    if (!o->out.empty()) {
      if (auto st = check_output_folder("--out", o->out); !st) {
        exit_code.value = fail(st.error().message);
        return;
      }
    }
    std::optional<VdaFlags> vda_flags;
    if (o->robots == "vda5050") {
      auto parsed = parse_vda_flags(*o);
      if (!parsed) {
        exit_code.value = usage_error(parsed.error().message);
        return;
      }
      vda_flags = std::move(parsed).value();
    }
    auto scenario = sim::resolve_scenario(o->scenario_file, o->sets);
    if (!scenario) {
      exit_code.value = fail(scenario.error().message);
      return;
    }
    std::optional<master::MasterOptions> vda_options;
    if (vda_flags) {
      auto made = master_options(*o, *vda_flags, *scenario);
      if (!made) {
        exit_code.value = fail(made.error().message);
        return;
      }
      vda_options = std::move(made).value();
    }
    std::error_code ec;
    std::filesystem::create_directories(o->state_dir, ec);
    if (ec) {
      exit_code.value = fail(fmt::format("--state-dir {}: {}", o->state_dir, ec.message()));
      return;
    }
    auto logger = server::make_stderr_logger("fleetpick");
    server::AuthSources sources;
    if (!o->tokens.empty()) sources.file = o->tokens;
    if (const char* env = std::getenv("FLEETPICK_TOKENS")) sources.env = env;
    sources.state_dir = o->state_dir;
    auto auth = server::load_auth(sources, std::cerr);
    if (!auth) {
      exit_code.value = fail(auth.error().message);
      return;
    }
    const std::string db = o->db.empty() ? o->state_dir + "/orders.db" : o->db;
    // What the store's callers do not hear of (a fire-and-forget change that
    // failed, a lost database connection, a failed reconnect) goes to the log.
    const auto log_store_error = [logger](const store::StoreError& e) {
      logger->warn("event=store_error code={} detail={}",
                   server::log_value(store::to_string(e.code)), server::log_value(e.message));
    };
    store::PostgresOptions pg_options;
    pg_options.on_background_error = log_store_error;
    store::SqliteOptions sqlite_options;
    sqlite_options.on_background_error = log_store_error;
    // A postgresql:// or postgres:// URI selects PostgreSQL; anything else is a file.
    auto store = store::is_postgres_uri(db)
                     ? store::open_postgres_store(db, std::move(pg_options))
                     : store::open_sqlite_store(db, std::move(sqlite_options));
    if (!store) {
      exit_code.value = fail(store.error().message);
      return;
    }
    auto site = SiteModel::build(*scenario, o->threads);
    if (!site) {
      exit_code.value = fail(site.error().message);
      return;
    }
    master::Master* vda = nullptr;
    if (vda_options) {
      auto made = master::Master::create(**site, std::move(*vda_options), *logger);
      if (!made) {
        exit_code.value = fail(made.error().message);
        return;
      }
      vda = made->get();
      options.adapter = std::move(made).value();
    }
    auto live = live::LiveSite::create(*scenario, **site, std::move(store).value(),
                                       std::move(options), *logger);
    if (!live) {
      exit_code.value = fail(live.error().message);
      return;
    }
    // A token bound to a picker the site does not have would refuse every
    // request of its tablet: refuse it at the start instead.
    if (auto st = server::check_picker_bindings(*auth, (*live)->pickers()); !st) {
      exit_code.value = fail(st.error().message);
      return;
    }
    server::HttpLimits limits;
    limits.max_body_bytes = o->max_body;
    limits.worker_threads = o->http_threads;
    limits.max_event_streams = o->event_streams;
    server::HttpServer http(**live, *auth, limits, *logger);
    // The dashboard draws the site with the report's map (docs/ui.md).
    http.set_layout_json(report::layout_json(**site).dump());
    if (auto st = http.bind(o->host, o->port); !st) {
      exit_code.value = fail(st.error().message);
      return;
    }
    auto recovered = (*live)->start();
    if (!recovered) {
      exit_code.value = fail(recovered.error().message);
      return;
    }
    std::thread http_thread([&http, &logger] {
      if (auto st = http.run(); !st)
        logger->error("event=http_failed detail={}", server::log_value(st.error().message));
    });
    logger->info("event=serving url={} speed={} pickers={} orders={} recovered={} db={}",
                 http.url(), o->speed, o->pickers, o->orders, *recovered, db);
    std::cout << "fleetpick: listening on " << http.url() << std::endl;

    // Stop on SIGINT/SIGTERM, or when the site's duration is over (which
    // sends SIGTERM to this process, so there is one way to stop).
    std::thread duration_watch([&] {
      if ((*live)->wait_until_done()) kill(getpid(), SIGTERM);
    });
    std::thread signal_waiter([&stop_signals] {
      int sig = 0;
      sigwait(&stop_signals, &sig);
    });
    signal_waiter.join();
    logger->info("event=stopping");
    http.stop();
    http_thread.join();
    (*live)->stop();
    duration_watch.join();
    if (vda) log_master_summary(*vda, *logger);
    if (!o->out.empty()) {
      auto result = (*live)->finish();
      if (!result) {
        exit_code.value = fail(result.error().message);
        return;
      }
      if (auto st = sim::write_run_files(o->out, *scenario, **site, *result, 0); !st) {
        exit_code.value = fail(st.error().message);
        return;
      }
      const sim::Kpis kpis = sim::compute_kpis(*result);
      std::cout << sim::summary_table(*scenario, *result, kpis, "serve");
    }
    logger->info("event=stopped");
  });
}

}  // namespace fleetpick::cli
