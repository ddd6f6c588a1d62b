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

#include <filesystem>
#include <iostream>
#include <thread>

#include "commands.h"
#include "fleetpick/live/live_site.h"
#include "fleetpick/report/report_data.h"
#include "fleetpick/server/auth.h"
#include "fleetpick/server/http_server.h"
#include "fleetpick/server/log.h"
#include "fleetpick/sim/metrics.h"
#include "fleetpick/sim/output.h"
#include "fleetpick/store/sqlite_store.h"
#include "output_paths.h"

namespace fleetpick::cli {
namespace {

int fail(const std::string& message) {
  std::cerr << "error: " << message << "\n";
  return 1;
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
    int threads = 2;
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
  cmd->add_option("--state-dir", o->state_dir,
                  "Folder for the order database and generated tokens")
      ->capture_default_str();
  cmd->add_option("--db", o->db, "SQLite order database (default: STATE_DIR/orders.db)");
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
  cmd->add_option("--threads", o->threads, "Threads for building the site")
      ->check(CLI::Range(1, 64));
  cmd->callback([o, &exit_code] {
    // Signals go to a waiting thread, not to a handler: the server stops
    // cleanly instead of exiting mid-write.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

    if (o->robots == "vda5050") {
      exit_code.value =
          fail("--robots vda5050: the VDA 5050 adapter is not built yet (docs/server.md, "
               "\"Robot adapters\"); use --robots sim");
      return;
    }
    auto scenario = sim::resolve_scenario(o->scenario_file, o->sets);
    if (!scenario) {
      exit_code.value = fail(scenario.error().message);
      return;
    }
    live::LiveOptions options;
    options.speed = o->speed;
    options.pickers = o->pickers == "people" ? sim::PickerMode::kExternal
                                             : sim::PickerMode::kSimulated;
    options.demo_orders = o->orders == "demo";
    if (!o->duration.empty()) {
      auto d = sim::parse_duration(o->duration);
      if (!d || *d <= Millis{0}) {
        exit_code.value =
            fail(fmt::format("--duration: expected a positive duration like 90s or 1h, got '{}'",
                             o->duration));
        return;
      }
      options.duration = *d;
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
    auto store = store::open_sqlite_store(db);
    if (!store) {
      exit_code.value = fail(store.error().message);
      return;
    }
    auto site = SiteModel::build(*scenario, o->threads);
    if (!site) {
      exit_code.value = fail(site.error().message);
      return;
    }
    auto live = live::LiveSite::create(*scenario, **site, std::move(store).value(),
                                       std::move(options), *logger);
    if (!live) {
      exit_code.value = fail(live.error().message);
      return;
    }
    server::HttpLimits limits;
    limits.max_body_bytes = o->max_body;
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
      if (auto st = http.run(); !st) logger->error("event=http_failed detail={}",
                                                    server::log_value(st.error().message));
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
      std::cout << sim::summary_table(*scenario, *result, kpis);
    }
    logger->info("event=stopped");
  });
}

}  // namespace fleetpick::cli
