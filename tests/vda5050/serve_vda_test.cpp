// End to end: `fleetpick serve --robots vda5050` (our master control) drives
// 20 `fleetpick agv-sim` vehicles through a real mosquitto started by the
// test, for a simulated shift at --speed 40. Orders go in through the API;
// the server stops by itself (--duration) and writes its books (--out).
//
// Checked: every acknowledged order is in the books exactly once; every
// line of it ends picked (the shift is long enough for all of them); served
// visits carry exactly the lines ordered (none picked twice, none lost);
// skips happen and their stops are served later; every message on the wire,
// both directions, validates against the official 2.1.0 schemas (ajv).
// The fault run adds a vehicle whose connection is killed mid-order (its
// lines are re-queued and completed by others; the re-queue time is
// printed and must be under 5 s), a broker restart mid-shift, and a garbage
// publisher; nothing is lost and the server keeps running.
#include <gtest/gtest.h>
#include <httplib.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "fleetpick/core/csv.h"
#include "fleetpick/vda5050/broker_config.h"
#include "fleetpick/vda5050/mqtt_client.h"
#include "server/serve_process.h"
#include "vda5050/broker.h"
#include "vda5050/child_process.h"
#include "vda5050/validator.h"

namespace {

using fleetpick::server::testing::ServeProcess;
using fleetpick::vda5050::MqttClient;
using fleetpick::vda5050::MqttMessage;
using fleetpick::vda5050::MqttOptions;
using fleetpick::vda5050::testing::ChildProcess;
using fleetpick::vda5050::testing::make_temp_dir;
using fleetpick::vda5050::testing::TestBroker;
using json = nlohmann::json;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

const std::string kWms = "wms-token-0123456789abcdef";
constexpr int kRobots = 20;
constexpr int kOrders = 80;  // 4 totes on each of the 20 robots

// Every message on uagv/#, as the broker delivers it.
class Tap {
 public:
  explicit Tap(int port, const fleetpick::vda5050::Credential* login = nullptr) {
    MqttOptions o;
    o.port = port;
    o.client_id = "test-tap";
    if (login) {
      o.username = login->username;
      o.password = login->password;
    }
    auto c = MqttClient::create(o, [this](MqttMessage m) {
      std::lock_guard lock(mu_);
      messages_.push_back(std::move(m));
    });
    if (c) {
      client_ = std::move(c).value();
      (void)client_->subscribe("uagv/#", 1);
    }
  }
  bool ready() { return client_ && client_->wait_subscribed(10s); }
  std::vector<MqttMessage> messages() {
    std::lock_guard lock(mu_);
    return messages_;
  }

 private:
  std::mutex mu_;
  std::vector<MqttMessage> messages_;
  std::unique_ptr<MqttClient> client_;
};

std::vector<std::string> skus_of_wms_export() {
  std::ifstream in(std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/orders/wms-export.csv");
  std::string line;
  std::getline(in, line);  // header
  std::set<std::string> skus;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string field;
    for (int i = 0; i < 3 && std::getline(ss, field, ','); ++i) {
    }
    if (!field.empty()) skus.insert(field);
  }
  return {skus.begin(), skus.end()};
}

// Rows of a CSV file as maps column -> value (no quoted commas in ours).
std::vector<std::map<std::string, std::string>> read_rows(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::vector<std::string> header;
  std::vector<std::map<std::string, std::string>> rows;
  if (!std::getline(in, line)) return rows;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) header.push_back(line);
  while (std::getline(in, line)) {
    std::map<std::string, std::string> row;
    std::stringstream ss(line);
    std::string field;
    for (size_t i = 0; i < header.size() && std::getline(ss, field, ','); ++i)
      row[header[i]] = field;
    rows.push_back(std::move(row));
  }
  return rows;
}

struct RunResult {
  std::string server_log;
  std::string agv_log;
  std::vector<MqttMessage> wire;
  fs::path out;
  std::set<std::string> acknowledged;  // external ids
  int lines_submitted = 0;
  int exit_status = -1;
};

struct Faults {
  bool kill_connection = false;
  bool restart_broker = false;
  bool garbage = false;
  // The broker as a site runs it: `fleetpick vda5050 broker-config`'s
  // logins and ACL; amr-002 tries to publish as amr-001.
  bool acl = false;
};

// broker-config's files in `dir` and a mosquitto running them.
std::unique_ptr<TestBroker> start_site_broker(const fs::path& dir) {
  for (int attempt = 0; attempt < 5; ++attempt) {
    const int port = fleetpick::vda5050::testing::free_loopback_port();
    auto p = ChildProcess::start(
        FLEETPICK_BIN, {"vda5050", "broker-config", "--robots", std::to_string(kRobots),
                        "--manufacturer", "fleetpick", "--out", dir.string(), "--bind", "127.0.0.1",
                        "--port", std::to_string(port)});
    if (!p.ok()) return nullptr;
    const int status = (*p)->wait_exit(30s);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) return nullptr;
    auto b = TestBroker::start_with_conf(dir / "mosquitto.conf", port);
    if (b.ok()) return std::move(b).value();
  }
  return nullptr;
}

void run_shift(const Faults& faults, RunResult& r) {
  const fs::path dir = make_temp_dir("fleetpick-serve-vda");
  r.out = dir / "out";
  std::unique_ptr<TestBroker> broker;
  fleetpick::vda5050::BrokerSite site;
  const fs::path credentials = dir / "mqtt" / "credentials.json";
  if (faults.acl) {
    fs::create_directories(dir / "mqtt");
    broker = start_site_broker(dir / "mqtt");
    ASSERT_TRUE(broker) << "broker-config or mosquitto failed";
    auto text = fleetpick::read_text_file(credentials.string());
    ASSERT_TRUE(text.ok());
    auto parsed = fleetpick::vda5050::parse_credentials_json(*text, credentials.string());
    ASSERT_TRUE(parsed.ok()) << parsed.error().message;
    site = std::move(parsed).value();
  } else {
    auto b = TestBroker::start();
    ASSERT_TRUE(b.ok()) << b.error().message;
    broker = std::move(b).value();
  }
  Tap tap(broker->port(), faults.acl ? &site.master : nullptr);
  ASSERT_TRUE(tap.ready());
  const std::string broker_address = "127.0.0.1:" + std::to_string(broker->port());

  ServeProcess::Options options;
  options.env["FLEETPICK_TOKENS"] = "wms:wms:" + kWms;
  std::vector<std::string> serve_args = {
      "serve",
      "--port",
      "0",
      "--scenario",
      std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/wms-orders.yaml",
      "--set",
      "robots.count=" + std::to_string(kRobots),
      "--set",
      "pickers.count=5",
      "--set",
      "policy.max_dwell=20s",
      "--orders",
      "api",
      "--pickers",
      "sim",
      "--robots",
      "vda5050",
      "--vda-broker",
      broker_address,
      "--vda-state-timeout",
      "3s",
      "--speed",
      "40",
      "--duration",
      "25min",
      "--state-dir",
      (dir / "state").string(),
      "--out",
      r.out.string()};
  std::vector<std::string> agv_args = {"agv-sim",
                                       "--broker",
                                       broker_address,
                                       "--robots",
                                       std::to_string(kRobots),
                                       "--pickers",
                                       "master",
                                       "--speed",
                                       "40",
                                       "--velocity",
                                       "1.0",
                                       "--state-interval",
                                       "1"};
  if (faults.acl) {
    serve_args.insert(serve_args.end(), {"--vda-credentials", credentials.string()});
    agv_args.insert(agv_args.end(), {"--credentials", credentials.string()});
  }
  if (faults.kill_connection)
    agv_args.insert(agv_args.end(), {"--kill-connection", "amr-003@240+300"});
  if (faults.garbage) agv_args.insert(agv_args.end(), {"--garbage-publisher", "amr-007"});
  auto server = ServeProcess::start(FLEETPICK_BIN, serve_args, options);
  ASSERT_TRUE(server.ok()) << server.error().message;
  auto agv = ChildProcess::start(FLEETPICK_BIN, agv_args);
  ASSERT_TRUE(agv.ok()) << agv.error().message;
  ASSERT_TRUE((*agv)->wait_for_output("vehicles online", 30s)) << (*agv)->output();

  std::unique_ptr<MqttClient> rogue;
  if (faults.acl) {
    // amr-002's login: once on its own state topic (the master must see
    // it, as a malformed state of amr-002), then as amr-001 (the ACL must
    // drop it: the master never hears of it).
    MqttOptions o;
    o.port = broker->port();
    o.client_id = "rogue-amr-002";
    o.username = site.vehicles[1].username;
    o.password = site.vehicles[1].password;
    auto c = MqttClient::create(o);
    ASSERT_TRUE(c.ok());
    rogue = std::move(c).value();
    ASSERT_TRUE(rogue->wait_connected(10s));
    ASSERT_TRUE(rogue->publish("uagv/v2/fleetpick/amr-002/state", "ROGUE-OWN", 1, false).ok());
    ASSERT_TRUE(rogue->publish("uagv/v2/fleetpick/amr-001/state", "ROGUE-FOREIGN", 1, false).ok());
    ASSERT_TRUE(rogue->flush(10s));
  }

  // The orders, all at the start of the shift, through the API.
  const auto skus = skus_of_wms_export();
  ASSERT_GT(skus.size(), 50u);
  httplib::Client c("127.0.0.1", (*server)->port());
  c.set_read_timeout(10, 0);
  for (int i = 0; i < kOrders; ++i) {
    json lines = json::array();
    const int n = 1 + i % 3;
    for (int k = 0; k < n; ++k)
      lines.push_back(
          {{"sku", skus[static_cast<size_t>(i * 7 + k * 13) % skus.size()]}, {"quantity", 1 + k}});
    const std::string id = "E2E-" + std::to_string(i);
    json body = {{"external_id", id}, {"lines", lines}};
    auto res =
        c.Post("/v1/orders", {{"Authorization", "Bearer " + kWms}, {"Idempotency-Key", "k-" + id}},
               body.dump(), "application/json");
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 201) << res->body;
    r.acknowledged.insert(id);
    r.lines_submitted += n;
  }

  {
    // Each robot shows what its vehicle reports (GET /v1/robots' vehicle).
    auto res = c.Get("/v1/robots", {{"Authorization", "Bearer " + kWms}});
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 200) << res->body;
    const json robots = json::parse(res->body)["robots"];
    ASSERT_EQ(robots.size(), static_cast<size_t>(kRobots)) << robots.dump();
    std::set<std::string> serials;
    for (const auto& robot : robots) {
      ASSERT_TRUE(robot["vehicle"].is_object()) << robot.dump();
      serials.insert(robot["vehicle"]["serial"].get<std::string>());
    }
    EXPECT_EQ(serials.size(), static_cast<size_t>(kRobots));
    EXPECT_TRUE(serials.count("amr-001") && serials.count("amr-020"));
  }

  if (faults.restart_broker) {
    // Mid-shift (about 10 min of site time in), while robots are busy.
    ASSERT_TRUE((*server)->wait_for_output("event=vda_robot_back robot=amr-020", 30s));
    ASSERT_TRUE((*server)->wait_for_output("event=pick_confirmed", 30s));
    ASSERT_TRUE(broker->restart().ok());
    ASSERT_TRUE((*server)->wait_for_output("event=vda_broker_reconnected", 30s))
        << (*server)->stderr_text();
  }

  ASSERT_TRUE((*server)->wait_for_output("event=stopped", 180s)) << (*server)->stderr_text();
  r.exit_status = (*server)->terminate();
  r.server_log = (*server)->stderr_text();
  (*agv)->terminate();
  r.agv_log = (*agv)->output();
  r.wire = tap.messages();
}

void check_books(const RunResult& r) {
  EXPECT_EQ(r.exit_status, 0) << r.server_log;
  EXPECT_EQ(r.server_log.find("event=world_failed"), std::string::npos);
  // Every acknowledged order once; all packed, every line picked.
  const auto orders = read_rows(r.out / "orders.csv");
  std::map<std::string, int> seen;
  int lines_picked = 0, packed = 0;
  for (const auto& o : orders) {
    const std::string id = o.at("order_id");
    ++seen[id];
    if (!o.at("packed_s").empty()) ++packed;
    EXPECT_LE(std::stoi(o.at("lines_picked")), std::stoi(o.at("lines"))) << id;
    lines_picked += std::stoi(o.at("lines_picked"));
  }
  for (const auto& id : r.acknowledged) EXPECT_EQ(seen[id], 1) << id << " in orders.csv";
  EXPECT_EQ(seen.size(), r.acknowledged.size());
  EXPECT_EQ(packed, kOrders) << "orders packed by the end of the shift; the server's log ends:\n"
                             << r.server_log.substr(
                                    r.server_log.size() > 6000 ? r.server_log.size() - 6000 : 0);
  if (packed != kOrders) {
    std::ofstream(r.out.parent_path() / "server.log") << r.server_log;
    std::ofstream(r.out.parent_path() / "agv.log") << r.agv_log;
    std::printf("[ serve-vda ] logs kept in %s\n", r.out.parent_path().c_str());
  }
  EXPECT_EQ(lines_picked, r.lines_submitted);
  // Served visits carry each line once: their lines add up to those ordered.
  const auto visits = read_rows(r.out / "visits.csv");
  int served_lines = 0, skips = 0, returns = 0;
  for (const auto& v : visits) {
    if (v.at("served") == "1") served_lines += std::stoi(v.at("lines"));
    if (v.at("served") == "0") ++skips;
    if (v.at("return_visit") == "1" && v.at("served") == "1") ++returns;
  }
  EXPECT_EQ(served_lines, r.lines_submitted);
  EXPECT_GT(skips, 0) << "max_dwell 20 s with 5 pickers for 20 robots should skip";
  EXPECT_GT(returns, 0) << "skipped stops are served on a later visit";
  std::printf("[ serve-vda ] %d orders, %d lines picked, %d skips, %d return visits served\n",
              packed, lines_picked, skips, returns);
  const size_t summary = r.server_log.find("event=vda_summary");
  ASSERT_NE(summary, std::string::npos);
  std::printf("[ serve-vda ] %s\n",
              r.server_log.substr(summary, r.server_log.find('\n', summary) - summary).c_str());
}

TEST(ServeVda, TwentyVehiclesPickAShiftWithSkipsAndEveryMessageIsSchemaValid) {
  RunResult r;
  ASSERT_NO_FATAL_FAILURE(run_shift(Faults{}, r));
  check_books(r);
  // Both directions: orders and instantActions from the master; state,
  // connection and factsheet from the vehicles.
  std::set<std::string> kinds;
  for (const auto& m : r.wire) kinds.insert(m.topic.substr(m.topic.rfind('/') + 1));
  for (const char* k : {"order", "instantActions", "state", "connection", "factsheet"})
    EXPECT_TRUE(kinds.count(k)) << "no " << k << " message on the wire";
  const fs::path scratch = make_temp_dir("fleetpick-serve-vda-wire");
  const auto v = fleetpick::vda5050::testing::validate_messages(r.wire, scratch);
  EXPECT_EQ(v.exit_code, 0) << v.output.substr(0, 4000);
  std::printf("[ serve-vda ] %zu messages on the wire validated: %s\n", r.wire.size(),
              v.output.substr(v.output.rfind('\n', v.output.size() - 2) + 1).c_str());
  EXPECT_EQ(r.server_log.find("vda_bad_message"), std::string::npos)
      << "our own vehicles sent nothing bad";
}

TEST(ServeVda, AKilledVehicleABrokerRestartAndGarbageLoseNothing) {
  RunResult r;
  ASSERT_NO_FATAL_FAILURE(run_shift(Faults{true, true, true, true}, r));
  check_books(r);
  // The killed vehicle: its last will took it out, its orders were
  // re-queued within 5 s of that; 300 s later it came back, was
  // resynchronised from its state and unloaded what it had picked.
  const size_t at = r.server_log.find("event=vda_requeued robot=amr-003");
  ASSERT_NE(at, std::string::npos) << r.server_log.substr(0, 8000);
  const std::string line = r.server_log.substr(at, r.server_log.find('\n', at) - at);
  std::printf("[ serve-vda ] %s\n", line.c_str());
  EXPECT_NE(line.find("CONNECTIONBROKEN"), std::string::npos) << line;
  const size_t ms_at = line.find("requeue_ms=");
  ASSERT_NE(ms_at, std::string::npos);
  EXPECT_LT(std::stod(line.substr(ms_at + 11)), 5000.0) << line;
  // Cut off carrying orders: requeued, or kept because a unit of them is in
  // its totes (which of the two depends on when the kill lands).
  EXPECT_EQ(line.find("orders_requeued=0 orders_kept=0 "), std::string::npos)
      << "amr-003 carried orders when it was cut off: " << line;
  EXPECT_NE(r.server_log.find("event=vda_robot_back robot=amr-003 at="), std::string::npos);
  EXPECT_NE(r.server_log.find("was=\"CONNECTIONBROKEN\""), std::string::npos);
  // The ACL: amr-002's login reached the master on its own topic only.
  EXPECT_NE(r.server_log.find("robot=amr-002 reason=\"malformed state\""), std::string::npos)
      << "the rogue's own-topic message should arrive";
  EXPECT_EQ(r.server_log.find("robot=amr-001 reason=\"malformed state\""), std::string::npos)
      << "the ACL let amr-002 publish as amr-001";
  // The garbage was counted and ignored.
  EXPECT_NE(r.server_log.find("reason=\"malformed state\""), std::string::npos);
  EXPECT_NE(r.server_log.find("event=vda_broker_reconnected"), std::string::npos);
}

// Another implementation's vehicles: npm vda-5050-lib's virtual AGVs (VDA
// 5050 2.0.0), with waitForTrigger added by tests/vda5050/virtual_agv_fleet.mjs,
// driven by our master over 2.0.0. They complete order sets with picks and
// with skips (cancelOrder, then a new order), and every state they send
// parses: the master logs no bad message.
TEST(ServeVda, OurMasterDrivesVdaLibVirtualAgvsThroughPicksAndSkips) {
  auto broker = TestBroker::start();
  ASSERT_TRUE(broker.ok()) << broker.error().message;
  const fs::path dir = make_temp_dir("fleetpick-serve-vdalib");
  const fs::path out = dir / "out";
  const std::string broker_address = "127.0.0.1:" + std::to_string((*broker)->port());
  ServeProcess::Options options;
  options.env["FLEETPICK_TOKENS"] = "wms:wms:" + kWms;
  constexpr int kVehicles = 3, kFewOrders = 9;
  auto server =
      ServeProcess::start(FLEETPICK_BIN,
                          {"serve",
                           "--port",
                           "0",
                           "--scenario",
                           std::string(FLEETPICK_SOURCE_DIR) + "/scenarios/wms-orders.yaml",
                           "--set",
                           "robots.count=" + std::to_string(kVehicles),
                           "--set",
                           "pickers.count=1",
                           "--set",
                           "policy.max_dwell=10s",
                           "--orders",
                           "api",
                           "--pickers",
                           "sim",
                           "--robots",
                           "vda5050",
                           "--vda-protocol",
                           "2.0.0",
                           "--vda-broker",
                           broker_address,
                           "--vda-state-timeout",
                           "5s",
                           "--speed",
                           "20",
                           "--duration",
                           "15min",
                           "--state-dir",
                           (dir / "state").string(),
                           "--out",
                           out.string()},
                          options);
  ASSERT_TRUE(server.ok()) << server.error().message;

  // The vehicles stand on the induction station's fiducial.
  httplib::Client c("127.0.0.1", (*server)->port());
  c.set_read_timeout(10, 0);
  auto layout_res = c.Get("/v1/layout", {{"Authorization", "Bearer " + kWms}});
  ASSERT_TRUE(layout_res);
  ASSERT_EQ(layout_res->status, 200);
  const json layout = json::parse(layout_res->body);
  std::string node;
  double x = 0, y = 0;
  for (const auto& st : layout["stations"]) {
    if (st["kind"] != "induction") continue;
    for (const auto& f : layout["fiducials"])
      if (std::abs(f["x"].get<double>() - st["x"].get<double>()) < 1e-6 &&
          std::abs(f["y"].get<double>() - st["y"].get<double>()) < 1e-6) {
        node = "F" + std::to_string(f["id"].get<int64_t>());
        x = f["x"].get<double>();
        y = f["y"].get<double>();
      }
    break;
  }
  ASSERT_FALSE(node.empty()) << "no induction fiducial in " << layout["stations"].dump();
  auto fleet = ChildProcess::start(
      NODE_BIN, {VDA_TEST_DIR "/virtual_agv_fleet.mjs", "--broker", broker_address, "--count",
                 std::to_string(kVehicles), "--node", node, "--x", std::to_string(x), "--y",
                 std::to_string(y), "--speed", "1.0", "--time-lapse", "20"});
  ASSERT_TRUE(fleet.ok()) << fleet.error().message;
  ASSERT_TRUE((*fleet)->wait_for_output("vehicles online", 30s)) << (*fleet)->output();

  const auto skus = skus_of_wms_export();
  for (int i = 0; i < kFewOrders; ++i) {
    json lines = json::array();
    for (int k = 0; k < 2; ++k)
      lines.push_back(
          {{"sku", skus[static_cast<size_t>(i * 11 + k * 29) % skus.size()]}, {"quantity", 1}});
    const std::string id = "LIB-" + std::to_string(i);
    auto res =
        c.Post("/v1/orders", {{"Authorization", "Bearer " + kWms}, {"Idempotency-Key", "k-" + id}},
               json{{"external_id", id}, {"lines", lines}}.dump(), "application/json");
    ASSERT_TRUE(res);
    ASSERT_EQ(res->status, 201) << res->body;
  }
  ASSERT_TRUE((*server)->wait_for_output("event=stopped", 120s)) << (*server)->stderr_text();
  EXPECT_EQ((*server)->terminate(), 0);
  (*fleet)->terminate();
  const std::string log = (*server)->stderr_text();

  const auto orders = read_rows(out / "orders.csv");
  int packed = 0, picked = 0;
  for (const auto& o : orders) {
    if (!o.at("packed_s").empty()) ++packed;
    picked += std::stoi(o.at("lines_picked"));
  }
  int served = 0, skipped = 0, returns = 0;
  for (const auto& v : read_rows(out / "visits.csv")) {
    served += v.at("served") == "1";
    skipped += v.at("served") == "0";
    returns += v.at("served") == "1" && v.at("return_visit") == "1";
  }
  std::printf(
      "[ serve-vdalib ] %d of %d orders packed, %d lines picked, %d served visits, "
      "%d skips, %d return visits\n",
      packed, kFewOrders, picked, served, skipped, returns);
  EXPECT_EQ(static_cast<int>(orders.size()), kFewOrders);
  EXPECT_EQ(packed, kFewOrders) << log.substr(log.size() > 6000 ? log.size() - 6000 : 0);
  EXPECT_EQ(picked, 2 * kFewOrders);
  EXPECT_GT(skipped, 0) << "one picker for three robots and max_dwell 10 s should skip";
  EXPECT_GT(returns, 0);
  EXPECT_EQ(log.find("vda_bad_message"), std::string::npos)
      << log.substr(log.find("vda_bad_message"), 600);
  // WARNINGs are fine (vda-5050-lib reports a cancelled wait as one); a
  // refused order is not.
  EXPECT_EQ(log.find("it refused order"), std::string::npos)
      << log.substr(log.find("it refused order"), 600);
  if (HasFailure()) {
    std::ofstream(dir / "server.log") << log;
    std::ofstream(dir / "fleet.log") << (*fleet)->output();
    std::printf("[ serve-vdalib ] logs kept in %s\n", dir.c_str());
  }
}

}  // namespace
