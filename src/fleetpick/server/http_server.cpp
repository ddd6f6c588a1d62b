#include "fleetpick/server/http_server.h"

#include <fmt/format.h>
#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>

#include "fleetpick/server/json_io.h"
#include "fleetpick/server/log.h"
#include "fleetpick/server/metrics.h"
#include "fleetpick/server/openapi.h"
#include "fleetpick/server/problem.h"
#include "fleetpick/server/ui_pages.h"

namespace fleetpick::server {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// How often an idle event stream checks that its client is still there.
constexpr Millis kStreamAliveCheck{250};
constexpr RoleMask kWmsRoles = role_bit(Role::kWms);
constexpr RoleMask kPickerRoles = role_bit(Role::kPicker);
constexpr RoleMask kAdminRoles = role_bit(Role::kAdmin);

struct Reply {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;
  bool streaming = false;  // the handler gave the response a content provider
};

Reply json_reply(int status, const json& body) {
  return {status, "application/json", dump_json(body), {}, false};
}

// What the request logger needs of a request the dispatcher handled; the
// logger runs on the same worker thread right after the response is written.
struct Trace {
  const httplib::Request* request = nullptr;  // the one dispatched
  bool dispatched = false;
  std::string_view route;
  std::string role = "-";
  std::string caller = "-";
  std::string fingerprint;
  Clock::time_point start;
  bool stream = false;
  bool recorded = false;  // metrics and log line written by the dispatcher
};
thread_local Trace t_trace;

std::string roles_text(RoleMask mask) {
  std::string text;
  for (const Role role : {Role::kWms, Role::kPicker, Role::kViewer, Role::kAdmin}) {
    if (role_allows(mask, role))
      text += fmt::format("{}{}", text.empty() ? "" : ", ", to_string(role));
  }
  return text;
}

bool json_media_type(std::string_view content_type) {
  std::string type(content_type.substr(0, content_type.find(';')));
  while (!type.empty() && type.back() == ' ') type.pop_back();
  std::transform(type.begin(), type.end(), type.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return type == "application/json" ||
         (type.starts_with("application/") && type.ends_with("+json"));
}

// The name of each query parameter, once per occurrence, in name order.
// From the raw request target, not Request::params: cpp-httplib drops a
// repeated identical "name=value" there, so ?after=0&after=0 would pass.
// Names are percent-decoded as cpp-httplib decodes the params the handlers
// read; empty pieces (?&) name nothing, as there.
std::vector<std::string> query_names(const std::string& target) {
  std::vector<std::string> names;
  const size_t mark = target.find('?');
  if (mark == std::string::npos) return names;
  std::string_view rest = std::string_view(target).substr(mark + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    const std::string_view piece = rest.substr(0, amp);
    if (!piece.empty())
      names.push_back(
          httplib::detail::decode_url(std::string(piece.substr(0, piece.find('='))), true));
    if (amp == std::string_view::npos) break;
    rest.remove_prefix(amp + 1);
  }
  std::sort(names.begin(), names.end());
  return names;
}

// Each query parameter the route does not take, and each it takes that is
// given more than once: the handlers read only the names they know, and the
// first value of each, so either would otherwise pass unnoticed.
std::vector<FieldError> query_errors(const httplib::Request& req, const RouteSpec& route) {
  std::vector<FieldError> errors;
  if (route.any_query) return errors;  // a screen: whatever the browser adds
  const std::vector<std::string> names = query_names(req.target);
  if (names.empty()) return errors;
  std::string takes;
  for (const std::string& name : route.query)
    takes += fmt::format("{}{}", takes.empty() ? "" : ", ", name);
  const std::string expected = takes.empty() ? "no query parameters" : "one of: " + takes;
  for (auto it = names.begin(); it != names.end() && errors.size() < kMaxFieldErrors;) {
    const auto next = std::find_if(it, names.end(), [&](const std::string& n) { return n != *it; });
    const std::string& name = *it;
    if (std::find(route.query.begin(), route.query.end(), name) == route.query.end()) {
      errors.push_back(
          {ParamIn::kQuery, name,
           fmt::format("query parameter {}: unknown; {} {} takes {}", name, route.method,
                       route.path, takes.empty() ? "no query parameters" : takes),
           expected});
    } else if (next - it > 1) {
      errors.push_back(
          {ParamIn::kQuery, name,
           fmt::format("query parameter {}: given {} times; expected once", name, next - it),
           "a single value"});
    }
    it = next;
  }
  return errors;
}

std::vector<std::string_view> segments(std::string_view path) {
  std::vector<std::string_view> out;
  size_t start = 1;  // paths start with '/'
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    const size_t end = slash == std::string_view::npos ? path.size() : slash;
    out.push_back(path.substr(start, end - start));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return out;
}

}  // namespace

bool match_path(std::string_view path_template, std::string_view path,
                std::vector<std::pair<std::string, std::string>>* params) {
  if (path.empty() || path.front() != '/') return false;
  const auto t = segments(path_template);
  const auto p = segments(path);
  if (t.size() != p.size()) return false;
  std::vector<std::pair<std::string, std::string>> found;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i].size() > 2 && t[i].front() == '{' && t[i].back() == '}') {
      if (p[i].empty()) return false;
      found.emplace_back(std::string(t[i].substr(1, t[i].size() - 2)), std::string(p[i]));
    } else if (t[i] != p[i]) {
      return false;
    }
  }
  if (params) *params = std::move(found);
  return true;
}

Status validate(const HttpLimits& limits) {
  if (limits.max_body_bytes < 1024 || limits.max_body_bytes > (size_t{1} << 30)) {
    return Error{"max_body_bytes: expected 1 KiB..1 GiB"};
  }
  if (limits.worker_threads < 2 || limits.worker_threads > 1024) {
    return Error{"worker_threads: expected 2..1024"};
  }
  if (limits.max_event_streams < 0 || limits.max_event_streams >= limits.worker_threads) {
    return Error{fmt::format(
        "max_event_streams: expected 0..{} (below worker_threads, which streams occupy)",
        limits.worker_threads - 1)};
  }
  for (const auto& [name, value] : {std::pair{"read_timeout", limits.read_timeout},
                                    std::pair{"write_timeout", limits.write_timeout},
                                    std::pair{"keep_alive_timeout", limits.keep_alive_timeout},
                                    std::pair{"event_heartbeat", limits.event_heartbeat}}) {
    if (value < Millis{1} || value > Millis{3'600'000}) {
      return Error{fmt::format("{}: expected 1 ms..1 h, got {} ms", name, value.count())};
    }
  }
  if (limits.keep_alive_max_requests < 1) return Error{"keep_alive_max_requests: expected >= 1"};
  if (limits.listen_backlog < 1 || limits.listen_backlog > 65535) {
    return Error{"listen_backlog: expected 1..65535"};
  }
  return {};
}

// cpp-httplib listens with a backlog of 5, compiled into the library, so a
// burst of new connections overflows it and waits out SYN retransmission
// (1 s and more). listen() again on the bound socket raises it.
class Listener : public httplib::Server {
 public:
  bool raise_backlog(int backlog) { return ::listen(svr_sock_, backlog) == 0; }
};

struct HttpServer::Impl {
  struct Call {
    const httplib::Request& http;
    httplib::Response& response;
    const RouteSpec& route;
    std::vector<std::pair<std::string, std::string>> params;
    Caller caller;
    json body;

    const std::string& param(std::string_view name) const {
      for (const auto& [k, v] : params) {
        if (k == name) return v;
      }
      static const std::string kEmpty;
      return kEmpty;
    }
    std::optional<std::string> query(const char* name) const {
      if (!http.has_param(name)) return std::nullopt;
      return http.get_param_value(name);
    }
    std::optional<std::string> header(const char* name) const {
      if (!http.has_header(name)) return std::nullopt;
      return http.get_header_value(name);
    }
    // The submission's key. Given twice (a client bug, or a proxy that adds
    // its own), which one is meant is unknown: a 400, as a query parameter
    // given twice is.
    Parsed<std::string> idempotency_key() const {
      const size_t given = http.get_header_value_count("Idempotency-Key");
      if (given > 1)
        return std::vector<FieldError>{
            {ParamIn::kHeader, "Idempotency-Key",
             fmt::format("header Idempotency-Key: given {} times; expected once", given),
             "one Idempotency-Key header"}};
      return parse_idempotency_key(header("Idempotency-Key"));
    }
  };
  using Handler = Reply (Impl::*)(Call&);
  struct RouteDef {
    RouteSpec spec;
    Handler handler;
  };

  Impl(SiteService& service_in, Authenticator auth_in, HttpLimits limits_in,
       spdlog::logger& logger_in)
      : service(service_in), auth(std::move(auth_in)), limits(limits_in), logger(logger_in) {}

  SiteService& service;
  const Authenticator auth;
  const HttpLimits limits;
  spdlog::logger& logger;
  Listener server;
  HttpMetrics metrics;
  std::string host;
  int bound_port = -1;
  std::string layout_json;  // set_layout_json(); "" = none

  std::mutex run_mu;
  std::condition_variable run_cv;
  bool running = false;
  bool stopping = false;

  mutable std::mutex streams_mu;
  bool streams_closed = false;  // stop() has closed them; no new ones
  std::map<uint64_t, std::unique_ptr<EventSubscription>> streams;
  uint64_t next_stream_id = 0;

  static const std::vector<RouteDef>& route_defs();
  void install();
  // body: the request body as read (by cpp-httplib for GET and OPTIONS, by
  // read_body() for the others); too_large: it was over the limit.
  void dispatch(const httplib::Request& req, httplib::Response& res, const std::string& body,
                bool too_large);
  void route_request(const httplib::Request& req, httplib::Response& res, const std::string& body,
                     bool too_large);
  // Counts and logs one request, from the trace the dispatcher left (or a
  // bare one for requests refused before routing).
  void record(const httplib::Request& req, const httplib::Response& res, const Trace& trace);
  void log_request(const httplib::Request& req, const httplib::Response& res);
  void write(httplib::Response& res, const Reply& reply);

  Reply problem_reply(const Problem& problem, const httplib::Request& req) const {
    Reply reply{problem.status, std::string(kProblemContentType), problem_body(problem, req.path),
                problem.headers, false};
    return reply;
  }
  Reply fail(const Call& call, const Problem& problem) const {
    return problem_reply(problem, call.http);
  }
  Reply fail(const Call& call, std::vector<FieldError> errors) const {
    return problem_reply(invalid_request(std::move(errors)), call.http);
  }
  // A service error; a kind the route does not declare is a bug in the
  // service (its contract lists the kinds per method): logged, and a 500.
  Reply fail(const Call& call, const ServiceError& error) const {
    Problem problem = problem_from(error);
    if (error.kind == ErrorKind::kInternal) {
      logger.error(
          LogLine("service_error").kv("route", call.route.path).kv("message", error.message).str());
      problem.detail = "internal error (logged by the server)";
    }
    return problem_reply(problem, call.http);
  }

  std::optional<uint32_t> id_param(const Call& call, const char* name,
                                   std::vector<FieldError>& errors) const {
    auto id = parse_id_param(call.param(name), ParamIn::kPath, name);
    if (!id.ok()) {
      errors.insert(errors.end(), id.errors().begin(), id.errors().end());
      return std::nullopt;
    }
    return id.value();
  }

  // ---------------------------------------------------------- handlers --
  Reply get_health(Call& call) {
    const Health health = service.health();
    if (!health.ok) {
      Problem p = problem(503, "unhealthy: " + health.detail);
      return fail(call, p);
    }
    return json_reply(200, {{"status", "ok"}});
  }

  Reply get_metrics(Call&) {
    std::vector<std::string> skipped;
    Reply reply{200,
                "text/plain; version=0.0.4; charset=utf-8",
                metrics.render(service.gauges(), open_streams(), &skipped),
                {},
                false};
    for (const auto& name : skipped) {
      logger.warn(LogLine("metrics_gauge_skipped")
                      .kv("name", name)
                      .kv("why", "not a valid Prometheus metric or label name")
                      .str());
    }
    return reply;
  }

  Reply get_openapi(Call&) {
    return {200, "application/yaml", std::string(openapi_document()), {}, false};
  }

  Reply get_site(Call&) { return json_reply(200, to_json(service.site())); }

  // Who the token is: a tablet whose token is bound to a picker offers only
  // that picker at log in.
  Reply get_me(Call& call) {
    std::optional<PickerView> bound;
    if (!call.caller.picker.empty()) {
      for (auto& p : service.pickers())
        if (p.label == call.caller.picker) bound = std::move(p);
      // serve checks every binding before it listens (check_picker_bindings):
      // a bound token whose picker is gone is a bug, not an unbound token.
      if (!bound)
        return fail(call, ServiceError{ErrorKind::kInternal, "",
                                       fmt::format("token '{}' is bound to picker {}, which the "
                                                   "site does not have",
                                                   call.caller.name, call.caller.picker),
                                       ""});
    }
    return json_reply(200, to_json(call.caller, bound));
  }

  // The screens (docs/ui.md). Public: the page holds no site data and no
  // token; everything it shows comes from API calls that carry the token
  // the user typed in. Revalidated on every load (no-cache + ETag), so a
  // new binary's page is picked up at once and an unchanged one costs a 304.
  Reply ui(Call& call, std::string_view name) {
    const auto page = ui_internal::ui_page(name);
    if (!page)  // a route naming a page the build does not embed: a bug
      return fail(call, ServiceError{ErrorKind::kInternal, "",
                                     fmt::format("no embedded page '{}'", name), ""});
    Reply reply{200, "text/html; charset=utf-8", std::string(page->html), {}, false};
    reply.headers = {{"Cache-Control", "no-cache"},
                     {"ETag", std::string(page->etag)},
                     {"Content-Security-Policy", std::string(page->content_security_policy)},
                     {"X-Content-Type-Options", "nosniff"},
                     {"Referrer-Policy", "no-referrer"},
                     {"X-Frame-Options", "DENY"}};
    if (const auto match = call.header("If-None-Match");
        match && match->find(page->etag) != std::string::npos) {
      reply.status = 304;
      reply.content_type.clear();
      reply.body.clear();
    }
    return reply;
  }
  Reply get_dashboard(Call& call) { return ui(call, "dashboard"); }
  Reply get_picker_ui(Call& call) { return ui(call, "picker"); }

  Reply get_layout(Call& call) {
    if (layout_json.empty())
      return fail(call, problem(404, "this server has no site layout to show"));
    return {200, "application/json", layout_json, {{"Cache-Control", "no-cache"}}, false};
  }

  Reply submit_order(Call& call) {
    std::vector<FieldError> errors;
    auto key = call.idempotency_key();
    if (!key.ok()) errors = key.errors();
    auto order = parse_order(call.body);
    if (!order.ok()) errors.insert(errors.end(), order.errors().begin(), order.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    SubmitOrders request{key.value(), {std::move(order.value())}};
    auto reply = service.submit_orders(request, call.caller);
    if (!reply.ok()) {
      // The service names fields of the batch form; this route's body is
      // the order itself.
      ServiceError error = reply.error();
      const auto unbatch = [](std::string& field, std::string& message) {
        if (field.starts_with("/orders/0")) field = field.substr(9);
        if (message.starts_with("orders[0].")) message = message.substr(10);
      };
      unbatch(error.field, error.message);
      for (ServiceError::Also& also : error.also) unbatch(also.field, also.message);
      return fail(call, error);
    }
    if (reply->orders.size() != 1) {
      return fail(call, ServiceError{ErrorKind::kInternal, "",
                                     fmt::format("submit_orders answered {} orders for one",
                                                 reply->orders.size()),
                                     ""});
    }
    const SubmittedOrder& submitted = reply->orders.front();
    Reply out = json_reply(submitted.created ? 201 : 200, to_json(submitted));
    out.headers.emplace_back("Location", fmt::format("/v1/orders/{}", submitted.id.value));
    return out;
  }

  Reply submit_order_batch(Call& call) {
    std::vector<FieldError> errors;
    auto key = call.idempotency_key();
    if (!key.ok()) errors = key.errors();
    auto orders = parse_order_batch(call.body);
    if (!orders.ok()) errors.insert(errors.end(), orders.errors().begin(), orders.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    const size_t count = orders.value().size();
    SubmitOrders request{key.value(), std::move(orders.value())};
    auto reply = service.submit_orders(request, call.caller);
    if (!reply.ok()) return fail(call, reply.error());
    if (reply->orders.size() != count) {
      return fail(call, ServiceError{ErrorKind::kInternal, "",
                                     fmt::format("submit_orders answered {} orders for {}",
                                                 reply->orders.size(), count),
                                     ""});
    }
    const bool any_created = std::any_of(reply->orders.begin(), reply->orders.end(),
                                         [](const SubmittedOrder& o) { return o.created; });
    return json_reply(any_created ? 201 : 200, to_json(reply.value()));
  }

  Reply get_order(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "order_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto order = service.order(OrderId{*id});
    if (!order.ok()) return fail(call, order.error());
    return json_reply(200, to_json(order.value()));
  }

  Reply list_orders(Call& call) {
    auto query =
        parse_order_query(call.query("external_id"), call.query("after"), call.query("limit"),
                          call.query("state"), call.query("changed_after"));
    if (!query.ok()) return fail(call, query.errors());
    auto page = service.list_orders(query.value());
    if (!page.ok()) return fail(call, page.error());
    return json_reply(200, to_json(page.value()));
  }

  Reply update_order(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "order_id", errors);
    auto update = parse_order_update(call.body);
    if (!update.ok()) errors.insert(errors.end(), update.errors().begin(), update.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    auto order = service.update_order(OrderId{*id}, update.value(), call.caller);
    if (!order.ok()) return fail(call, order.error());
    return json_reply(200, to_json(order.value()));
  }

  Reply cancel_order(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "order_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto order = service.cancel_order(OrderId{*id}, call.caller);
    if (!order.ok()) return fail(call, order.error());
    return json_reply(200, to_json(order.value()));
  }

  Reply log_in(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    auto zone = parse_login(call.body);
    if (!zone.ok()) errors.insert(errors.end(), zone.errors().begin(), zone.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    auto session = service.log_in(LogIn{PickerId{*id}, zone.value()}, call.caller);
    if (!session.ok()) return fail(call, session.error());
    return json_reply(201, to_json(session.value()));
  }

  Reply log_out(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto done = service.log_out(PickerId{*id}, call.caller);
    if (!done.ok()) return fail(call, done.error());
    return {204, "", "", {}, false};
  }

  Reply get_task(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto task = service.next_task(PickerId{*id}, call.caller);
    if (!task.ok()) return fail(call, task.error());
    return json_reply(200, to_json(task.value()));
  }

  Reply confirm_pick(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    auto pick = parse_pick(call.body, PickerId{id.value_or(0)});
    if (!pick.ok()) errors.insert(errors.end(), pick.errors().begin(), pick.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    auto receipt = service.confirm_pick(pick.value(), call.caller);
    if (!receipt.ok()) return fail(call, receipt.error());
    return json_reply(200, to_json(receipt.value()));
  }

  Reply report_short(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    auto report = parse_short(call.body, PickerId{id.value_or(0)});
    if (!report.ok()) errors.insert(errors.end(), report.errors().begin(), report.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    auto receipt = service.report_short(report.value(), call.caller);
    if (!receipt.ok()) return fail(call, receipt.error());
    return json_reply(200, to_json(receipt.value()));
  }

  Reply list_robots(Call&) {
    json robots = json::array();
    for (const auto& robot : service.robots()) robots.push_back(to_json(robot));
    return json_reply(200, {{"robots", std::move(robots)}});
  }

  Reply get_robot(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "robot_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto robot = service.robot(RobotId{*id});
    if (!robot.ok()) return fail(call, robot.error());
    return json_reply(200, to_json(robot.value()));
  }

  Reply set_paused(Call& call, bool paused) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "robot_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto robot = service.set_robot_paused(RobotId{*id}, paused, call.caller);
    if (!robot.ok()) return fail(call, robot.error());
    return json_reply(200, to_json(robot.value()));
  }
  Reply pause_robot(Call& call) { return set_paused(call, true); }
  Reply resume_robot(Call& call) { return set_paused(call, false); }

  Reply list_pickers(Call&) {
    json pickers = json::array();
    for (const auto& picker : service.pickers()) pickers.push_back(to_json(picker));
    return json_reply(200, {{"pickers", std::move(pickers)}});
  }

  Reply get_picker(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    if (!id) return fail(call, std::move(errors));
    auto picker = service.picker(PickerId{*id});
    if (!picker.ok()) return fail(call, picker.error());
    return json_reply(200, to_json(picker.value()));
  }

  Reply set_picker_zone(Call& call) {
    std::vector<FieldError> errors;
    const auto id = id_param(call, "picker_id", errors);
    auto zone = parse_zone_change(call.body);
    if (!zone.ok()) errors.insert(errors.end(), zone.errors().begin(), zone.errors().end());
    if (!errors.empty()) return fail(call, std::move(errors));
    auto picker = service.set_picker_zone(PickerId{*id}, zone.value(), call.caller);
    if (!picker.ok()) return fail(call, picker.error());
    return json_reply(200, to_json(picker.value()));
  }

  Reply list_visits(Call& call) {
    auto query = parse_visit_query(call.query("limit"), call.query("robot"));
    if (!query.ok()) return fail(call, query.errors());
    auto visits = service.visits(query.value());
    if (!visits.ok()) return fail(call, visits.error());
    json out = json::array();
    for (const auto& visit : visits.value()) out.push_back(to_json(visit));
    return json_reply(200, {{"visits", std::move(out)}});
  }

  Reply get_kpis(Call&) { return json_reply(200, to_json(service.kpis())); }
  Reply get_kpi_history(Call&) { return json_reply(200, to_json(service.kpi_history())); }

  Reply get_dwell_settings(Call&) { return json_reply(200, to_json(service.dwell_settings())); }

  Reply update_dwell_settings(Call& call) {
    auto patch = parse_dwell_patch(call.body);
    if (!patch.ok()) return fail(call, patch.errors());
    auto settings = service.update_dwell_settings(patch.value(), call.caller);
    if (!settings.ok()) return fail(call, settings.error());
    return json_reply(200, to_json(settings.value()));
  }

  int open_streams() const {
    std::lock_guard lock(streams_mu);
    return static_cast<int>(streams.size());
  }

  Reply stream_events(Call& call) {
    auto filter = parse_event_types(call.query("types"));
    auto resume = parse_last_event_id(call.header("Last-Event-ID"), call.query("last_event_id"));
    if (!filter.ok() || !resume.ok()) {
      std::vector<FieldError> errors;
      if (!filter.ok()) errors = filter.errors();
      if (!resume.ok()) errors.insert(errors.end(), resume.errors().begin(), resume.errors().end());
      return fail(call, std::move(errors));
    }
    EventSubscription* subscription = nullptr;
    uint64_t id = 0;
    {
      // Held across subscribe() so that two requests cannot both take the
      // last slot. Lock order: streams_mu, then the hub's.
      std::lock_guard lock(streams_mu);
      if (streams_closed) return fail(call, problem(503, "the server is stopping"));
      if (static_cast<int>(streams.size()) >= limits.max_event_streams) {
        Problem p = problem(503, fmt::format("all {} event stream slots are in use; retry later",
                                             limits.max_event_streams));
        p.headers.emplace_back("Retry-After", "5");
        return fail(call, p);
      }
      auto subscribed = service.subscribe(filter.value(), resume.value());
      if (!subscribed.ok()) return fail(call, subscribed.error());
      subscription = subscribed.value().get();
      id = ++next_stream_id;
      streams.emplace(id, std::move(subscribed.value()));
    }
    call.response.set_header("Cache-Control", "no-store");
    call.response.set_header("X-Accel-Buffering", "no");
    const Millis heartbeat = limits.event_heartbeat;
    call.response.set_chunked_content_provider(
        "text/event-stream",
        [subscription, heartbeat, opened = false](size_t, httplib::DataSink& sink) mutable {
          if (!opened) {
            // Sent at once so that the client sees the stream open before
            // the first event.
            opened = true;
            const std::string hello = "retry: 3000\n: stream open\n\n";
            return sink.write(hello.data(), hello.size());
          }
          // Waited for in slices, checking that the client is still there:
          // one that left without a word frees its slot (of a few) within a
          // slice, not at the next heartbeat's failed write.
          Millis waited{0};
          EventSubscription::Next next;
          while (true) {
            const Millis slice = std::min(heartbeat - waited, kStreamAliveCheck);
            next = subscription->next(slice);
            if (next.status != EventSubscription::Status::kTimeout) break;
            waited += slice;
            if (waited >= heartbeat) break;  // the keep-alive below
            if (!sink.is_writable()) return false;
          }
          if (next.status == EventSubscription::Status::kClosed) {
            sink.done();
            return true;
          }
          std::string out;
          if (next.status == EventSubscription::Status::kTimeout) {
            out = ": keep-alive\n\n";
          } else if (next.status == EventSubscription::Status::kLoss) {
            // Its id is the seq it accounts up to, so that a client that
            // reconnects from here resumes after it rather than being told
            // again (for unknown_id: this server's latest seq).
            const Loss& loss = next.loss;
            out = fmt::format(
                "id: {}\nevent: dropped\ndata: {{\"dropped\":{},\"reason\":\"{}\"}}\n\n",
                loss.through, loss.count, to_string(loss.reason));
          } else {
            const Delivery& d = next.delivery;
            if (d.dropped_before > 0) {
              out += fmt::format("event: dropped\ndata: {{\"dropped\":{},\"reason\":\"{}\"}}\n\n",
                                 d.dropped_before, to_string(DropReason::kSlow));
            }
            out += fmt::format("id: {}\nevent: {}\n", d.event.seq, to_string(d.event.kind));
            // A data field cannot hold a newline; each line gets its own.
            std::string_view data = d.event.data;
            while (true) {
              const size_t nl = data.find('\n');
              out += fmt::format("data: {}\n", data.substr(0, nl));
              if (nl == std::string_view::npos) break;
              data.remove_prefix(nl + 1);
            }
            out += "\n";
          }
          return sink.write(out.data(), out.size());
        },
        [this, id](bool) {
          std::unique_ptr<EventSubscription> ended;
          {
            std::lock_guard lock(streams_mu);
            const auto it = streams.find(id);
            if (it != streams.end()) {
              ended = std::move(it->second);
              streams.erase(it);
            }
          }
        });
    Reply reply;
    reply.streaming = true;
    return reply;
  }
};

const std::vector<HttpServer::Impl::RouteDef>& HttpServer::Impl::route_defs() {
  struct Def {
    const char* method;
    const char* path;
    const char* operation_id;
    RoleMask roles;
    bool body, body_optional, stream;
    std::vector<int> statuses;       // the route's own
    std::vector<ErrorKind> kinds;    // service errors it passes on
    std::vector<const char*> query;  // every one OpenAPI declares for the operation
    Handler handler;
  };
  using K = ErrorKind;
  static const std::vector<RouteDef> defs = [] {
    const std::vector<Def> table = {
        {"GET",
         "/healthz",
         "getHealth",
         0,
         false,
         false,
         false,
         {200, 503},
         {},
         {},
         &Impl::get_health},
        {"GET",
         "/metrics",
         "getMetrics",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::get_metrics},
        {"GET",
         "/v1/openapi.yaml",
         "getOpenApi",
         0,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::get_openapi},
        {"GET",
         "/v1/site",
         "getSite",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::get_site},
        {"GET", "/v1/me", "getCaller", kAnyRole, false, false, false, {200}, {}, {}, &Impl::get_me},
        {"GET",
         "/",
         "getDashboard",
         0,
         false,
         false,
         false,
         {200, 304},
         {},
         {},
         &Impl::get_dashboard},
        {"GET",
         "/picker",
         "getPickerScreen",
         0,
         false,
         false,
         false,
         {200, 304},
         {},
         {},
         &Impl::get_picker_ui},
        {"GET",
         "/v1/layout",
         "getLayout",
         kAnyRole,
         false,
         false,
         false,
         {200, 404},
         {},
         {},
         &Impl::get_layout},
        {"POST",
         "/v1/orders",
         "submitOrder",
         kWmsRoles,
         true,
         false,
         false,
         {200, 201, 400},
         {K::kBadInput, K::kUnknownSku, K::kConflict},
         {},
         &Impl::submit_order},
        {"GET",
         "/v1/orders",
         "listOrders",
         kAnyRole,
         false,
         false,
         false,
         {200, 400},
         {K::kUnavailable},
         {"after", "changed_after", "external_id", "limit", "state"},
         &Impl::list_orders},
        {"POST",
         "/v1/order-batches",
         "submitOrderBatch",
         kWmsRoles,
         true,
         false,
         false,
         {200, 201, 400},
         {K::kBadInput, K::kUnknownSku, K::kConflict},
         {},
         &Impl::submit_order_batch},
        {"GET",
         "/v1/orders/{order_id}",
         "getOrder",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {K::kNotFound},
         {},
         &Impl::get_order},
        {"PATCH",
         "/v1/orders/{order_id}",
         "updateOrder",
         kWmsRoles,
         true,
         false,
         false,
         {200},
         {K::kNotFound, K::kConflict},
         {},
         &Impl::update_order},
        {"POST",
         "/v1/orders/{order_id}/cancel",
         "cancelOrder",
         kWmsRoles,
         false,
         false,
         false,
         {200},
         {K::kNotFound, K::kConflict},
         {},
         &Impl::cancel_order},
        {"POST",
         "/v1/pickers/{picker_id}/session",
         "logIn",
         kPickerRoles,
         true,
         true,
         false,
         {201},
         {K::kNotFound, K::kForbidden, K::kBadInput, K::kConflict},
         {},
         &Impl::log_in},
        {"DELETE",
         "/v1/pickers/{picker_id}/session",
         "logOut",
         kPickerRoles,
         false,
         false,
         false,
         {204},
         {K::kNotFound, K::kForbidden, K::kConflict},
         {},
         &Impl::log_out},
        {"GET",
         "/v1/pickers/{picker_id}/task",
         "getTask",
         kPickerRoles,
         false,
         false,
         false,
         {200},
         {K::kNotFound, K::kForbidden, K::kConflict},
         {},
         &Impl::get_task},
        {"POST",
         "/v1/pickers/{picker_id}/picks",
         "confirmPick",
         kPickerRoles,
         true,
         false,
         false,
         {200},
         {K::kNotFound, K::kForbidden, K::kMismatch, K::kUnknownSku, K::kConflict},
         {},
         &Impl::confirm_pick},
        {"POST",
         "/v1/pickers/{picker_id}/shorts",
         "reportShort",
         kPickerRoles,
         true,
         false,
         false,
         {200},
         {K::kNotFound, K::kForbidden, K::kBadInput, K::kConflict},
         {},
         &Impl::report_short},
        {"GET",
         "/v1/robots",
         "listRobots",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::list_robots},
        {"GET",
         "/v1/robots/{robot_id}",
         "getRobot",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {K::kNotFound},
         {},
         &Impl::get_robot},
        {"POST",
         "/v1/robots/{robot_id}/pause",
         "pauseRobot",
         kAdminRoles,
         false,
         false,
         false,
         {200},
         {K::kNotFound, K::kConflict},
         {},
         &Impl::pause_robot},
        {"POST",
         "/v1/robots/{robot_id}/resume",
         "resumeRobot",
         kAdminRoles,
         false,
         false,
         false,
         {200},
         {K::kNotFound, K::kConflict},
         {},
         &Impl::resume_robot},
        {"GET",
         "/v1/pickers",
         "listPickers",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::list_pickers},
        {"GET",
         "/v1/pickers/{picker_id}",
         "getPicker",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {K::kNotFound},
         {},
         &Impl::get_picker},
        {"PUT",
         "/v1/pickers/{picker_id}/zone",
         "setPickerZone",
         kAdminRoles,
         true,
         false,
         false,
         {200},
         {K::kNotFound, K::kBadInput, K::kConflict},
         {},
         &Impl::set_picker_zone},
        {"GET",
         "/v1/visits",
         "listVisits",
         kAnyRole,
         false,
         false,
         false,
         {200, 400},
         {K::kNotFound},
         {"limit", "robot"},
         &Impl::list_visits},
        {"GET",
         "/v1/kpis",
         "getKpis",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::get_kpis},
        {"GET",
         "/v1/kpis/history",
         "getKpiHistory",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::get_kpi_history},
        {"GET",
         "/v1/settings/dwell",
         "getDwellSettings",
         kAnyRole,
         false,
         false,
         false,
         {200},
         {},
         {},
         &Impl::get_dwell_settings},
        {"PATCH",
         "/v1/settings/dwell",
         "updateDwellSettings",
         kAdminRoles,
         true,
         false,
         false,
         {200},
         {K::kBadInput},
         {},
         &Impl::update_dwell_settings},
        {"GET",
         "/v1/events",
         "streamEvents",
         kAnyRole,
         false,
         false,
         true,
         {200, 400, 503},
         {K::kUnavailable},
         {"types", "last_event_id"},
         &Impl::stream_events},
    };
    std::vector<RouteDef> out;
    for (const Def& d : table) {
      RouteSpec spec{d.method, d.path,     d.operation_id,
                     d.roles,  d.body,     d.body_optional,
                     d.stream, d.statuses, {d.query.begin(), d.query.end()}};
      // The two screens are pages a person bookmarks or follows a link to:
      // what a browser, a campaign tag or a kiosk adds to their address is
      // none of the API's business.
      const std::string_view id = d.operation_id;
      spec.any_query = id == "getDashboard" || id == "getPickerScreen";
      std::vector<int>& s = spec.statuses;
      s.push_back(500);                       // the exception handler, and undeclared replies
      if (!spec.any_query) s.push_back(400);  // a query parameter it does not take, or one twice
      if (d.roles != 0) {
        s.push_back(401);
        if (d.roles != kAnyRole) s.push_back(403);
      }
      if (d.body) s.insert(s.end(), {400, 413, 415});
      if (spec.path.find('{') != std::string::npos) s.insert(s.end(), {400, 404});
      if (!d.kinds.empty()) s.push_back(503);  // any service call may find the site unavailable
      for (const ErrorKind kind : d.kinds) s.push_back(status_of(kind));
      std::sort(s.begin(), s.end());
      s.erase(std::unique(s.begin(), s.end()), s.end());
      out.push_back({std::move(spec), d.handler});
    }
    return out;
  }();
  return defs;
}

void HttpServer::Impl::write(httplib::Response& res, const Reply& reply) {
  res.status = reply.status;
  for (const auto& [k, v] : reply.headers) res.set_header(k, v);
  if (!reply.streaming && !reply.content_type.empty())
    res.set_content(reply.body, reply.content_type);
}

void HttpServer::Impl::dispatch(const httplib::Request& req, httplib::Response& res,
                                const std::string& body, bool too_large) {
  route_request(req, res, body, too_large);
  // Recorded before cpp-httplib writes the response, so that a client that
  // has its reply finds it counted (the logger callback runs only after the
  // write).
  record(req, res, t_trace);
  t_trace.recorded = true;
}

void HttpServer::Impl::route_request(const httplib::Request& req, httplib::Response& res,
                                     const std::string& body, bool too_large) {
  t_trace = Trace{};
  t_trace.request = &req;
  t_trace.dispatched = true;
  t_trace.start = Clock::now();
  const std::string method = req.method == "HEAD" ? "GET" : req.method;

  const RouteDef* route = nullptr;
  std::vector<std::pair<std::string, std::string>> params;
  std::string allowed;
  for (const RouteDef& def : route_defs()) {
    if (!match_path(def.spec.path, req.path, &params)) continue;
    allowed += fmt::format("{}{}", allowed.empty() ? "" : ", ", def.spec.method);
    if (def.spec.method == method) {
      route = &def;
      break;
    }
  }
  if (route == nullptr) {
    if (allowed.empty()) {
      t_trace.route = "unmatched";
      write(res,
            problem_reply(problem(404, fmt::format("no route {} {}", req.method, req.path)), req));
      return;
    }
    // Name the route for the metrics: the first template the path matches.
    for (const RouteDef& def : route_defs()) {
      if (match_path(def.spec.path, req.path)) {
        t_trace.route = def.spec.path;
        break;
      }
    }
    Problem p = problem(
        405, fmt::format("{} does not take {}; it takes {}", req.path, req.method, allowed));
    p.headers.emplace_back("Allow", allowed);
    write(res, problem_reply(p, req));
    return;
  }
  const RouteSpec& spec = route->spec;
  t_trace.route = spec.path;
  t_trace.stream = spec.stream;

  Call call{req, res, spec, std::move(params), Caller{}, json()};
  if (spec.roles != 0) {
    // Two credentials (a client bug, or a proxy that adds its own): which
    // one speaks is unknown, so neither does.
    if (const size_t given = req.get_header_value_count("Authorization"); given > 1) {
      Problem p = problem(
          401, fmt::format("the Authorization header is given {} times; expected once", given));
      p.headers.emplace_back("WWW-Authenticate",
                             "Bearer realm=\"fleetpick\", error=\"invalid_request\"");
      write(res, problem_reply(p, req));
      return;
    }
    const auto outcome = auth.authenticate(call.header("Authorization"));
    t_trace.fingerprint = outcome.fingerprint;
    if (!outcome.caller) {
      Problem p = problem(401, outcome.failure == Authenticator::Failure::kMissing
                                   ? "no bearer token: send Authorization: Bearer <token>"
                               : outcome.failure == Authenticator::Failure::kMalformed
                                   ? "the Authorization header is not 'Bearer <token>'"
                                   : "the bearer token is not valid");
      p.headers.emplace_back("WWW-Authenticate",
                             outcome.failure == Authenticator::Failure::kMissing
                                 ? "Bearer realm=\"fleetpick\""
                                 : "Bearer realm=\"fleetpick\", error=\"invalid_token\"");
      write(res, problem_reply(p, req));
      return;
    }
    call.caller = *outcome.caller;
    t_trace.role = to_string(call.caller.role);
    t_trace.caller = call.caller.name;
    if (!role_allows(spec.roles, call.caller.role)) {
      write(res, problem_reply(problem(403, fmt::format("role {} may not call {} {}; allowed: {}",
                                                        to_string(call.caller.role), spec.method,
                                                        spec.path, roles_text(spec.roles))),
                               req));
      return;
    }
  }

  // After authentication, as the body checks, so that who may not call the
  // route learns that first.
  if (auto errors = query_errors(req, spec); !errors.empty()) {
    write(res, problem_reply(invalid_request(std::move(errors)), req));
    return;
  }
  if (too_large) {
    // Only now, so that who may not call the route learns that first.
    const std::string detail =
        fmt::format("the request body exceeds the limit of {} bytes", limits.max_body_bytes);
    Problem p = problem(413, detail);
    p.errors.push_back({ParamIn::kBody, "", detail,
                        fmt::format("a body of at most {} bytes", limits.max_body_bytes)});
    write(res, problem_reply(p, req));
    return;
  }
  if (spec.body) {
    if (body.empty()) {
      if (!spec.body_optional) {
        write(res,
              problem_reply(
                  invalid_request({{ParamIn::kBody, "", "body: missing", "a JSON object"}}), req));
        return;
      }
      call.body = json::object();
    } else {
      const std::string content_type = req.get_header_value("Content-Type");
      if (!json_media_type(content_type)) {
        write(res, problem_reply(
                       problem(415, fmt::format("Content-Type {}: expected application/json",
                                                content_type.empty() ? "missing"
                                                                     : "'" + content_type + "'")),
                       req));
        return;
      }
      auto parsed = parse_json_body(body);
      if (!parsed.ok()) {
        Problem p =
            invalid_request({{ParamIn::kBody, "", parsed.error().message, "a JSON object"}});
        p.slug = "malformed-json";
        p.title = "Malformed JSON";
        write(res, problem_reply(p, req));
        return;
      }
      call.body = std::move(parsed.value());
    }
  } else if (body.find_first_not_of(" \t\r\n") != std::string::npos) {
    // A route that reads no body refuses one rather than ignoring what the
    // client meant by it (a cancel "reason" that would be lost). `{}` is
    // let through: some HTTP clients send it with every POST.
    auto parsed = parse_json_body(body);
    if (!parsed.ok() || !parsed.value().is_object() || !parsed.value().empty()) {
      const std::string detail =
          fmt::format("{} {} takes no body: nothing in it would be read", spec.method, spec.path);
      write(res,
            problem_reply(invalid_request({{ParamIn::kBody, "", detail, "no body, or {}"}}), req));
      return;
    }
  }

  Reply reply = (this->*(route->handler))(call);
  if (!std::binary_search(spec.statuses.begin(), spec.statuses.end(), reply.status)) {
    metrics.count_undeclared();
    logger.error(LogLine("undeclared_status")
                     .kv("method", spec.method)
                     .kv("route", spec.path)
                     .kv("status", reply.status)
                     .kv("body", reply.body.substr(0, 300))
                     .str());
    reply = problem_reply(problem(500, "internal error (logged by the server)"), req);
  }
  write(res, reply);
}

void HttpServer::Impl::log_request(const httplib::Request& req, const httplib::Response& res) {
  Trace trace = std::move(t_trace);
  t_trace = Trace{};
  // A trace left by a request whose response was never logged (its client
  // went away) belongs to another request.
  if (trace.request != &req) trace = Trace{};
  if (!trace.recorded) record(req, res, trace);
}

void HttpServer::Impl::record(const httplib::Request& req, const httplib::Response& res,
                              const Trace& trace) {
  std::string route(trace.route);
  if (!trace.dispatched) {
    // Refused before routing (an oversize body, an unreadable request).
    route = "unmatched";
    for (const RouteDef& def : route_defs()) {
      if (match_path(def.spec.path, req.path)) {
        route = def.spec.path;
        break;
      }
    }
  }
  std::optional<std::chrono::microseconds> latency;
  if (trace.dispatched && !trace.stream) {
    latency = std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - trace.start);
  }
  metrics.record(req.method, route, res.status, latency);
  LogLine line("request");
  line.kv("method", req.method).kv("route", route).kv("status", res.status);
  if (latency) line.kv("us", static_cast<int64_t>(latency->count()));
  line.kv("role", trace.role).kv("caller", trace.caller);
  if (!trace.fingerprint.empty() && trace.caller == "-") line.kv("token_fp", trace.fingerprint);
  line.kv("remote", req.remote_addr);
  logger.info(line.str());
}

void HttpServer::Impl::install() {
  // One catch-all per method: routing is ours (route_defs), so that 404,
  // 405 and the route table are one thing.
  const auto handler = [this](const httplib::Request& req, httplib::Response& res) {
    dispatch(req, res, req.body, false);
  };
  // Bodies are read here rather than by cpp-httplib, whose 0.11 limit
  // (set_payload_max_length) holds only for a Content-Length body: a
  // chunked one would be buffered whole, however large. Past the limit the
  // rest is read and dropped, so that the connection stays usable.
  const auto reading_handler = [this](const httplib::Request& req, httplib::Response& res,
                                      const httplib::ContentReader& reader) {
    std::string body;
    bool too_large = false;
    // Neither Content-Length nor Transfer-Encoding: no body (RFC 9112 6.3).
    // cpp-httplib would read one until the connection closes.
    const bool has_body = req.has_header("Content-Length") || req.has_header("Transfer-Encoding");
    const bool read = !has_body || reader([&](const char* data, size_t n) {
      if (too_large || body.size() + n > limits.max_body_bytes) {
        too_large = true;
        body.clear();
      } else {
        body.append(data, n);
      }
      return true;
    });
    // A Content-Length over the limit: cpp-httplib has skipped the body and
    // set 413.
    if (!read && res.status == 413) too_large = true;
    if (!read && !too_large) {
      res.status = 400;
      res.set_content(problem_body(problem(400, "the request body could not be read"), req.path),
                      std::string(kProblemContentType));
      return;
    }
    res.status = -1;
    dispatch(req, res, body, too_large);
  };
  server.Get(".*", handler);
  server.Options(".*", handler);
  server.Post(".*", reading_handler);
  server.Put(".*", reading_handler);
  server.Patch(".*", reading_handler);
  server.Delete(".*", reading_handler);
  // A GET or OPTIONS takes no body; cpp-httplib would buffer a chunked one
  // whole before routing. Refused before it is read.
  server.set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
    if ((req.method == "GET" || req.method == "HEAD" || req.method == "OPTIONS") &&
        req.has_header("Transfer-Encoding")) {
      res.status = 400;
      res.set_header("Connection", "close");
      res.set_content(
          problem_body(problem(400, fmt::format("a {} request takes no body", req.method)),
                       req.path),
          std::string(kProblemContentType));
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  server.set_error_handler(httplib::Server::HandlerWithResponse([this](const httplib::Request& req,
                                                                       httplib::Response& res) {
    // Our own replies carry their problem body; this fills the ones
    // cpp-httplib makes itself (413 for an oversize body, 400 for an
    // unreadable request).
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    const std::string detail =
        res.status == 413
            ? fmt::format("the request body exceeds the limit of {} bytes", limits.max_body_bytes)
            : fmt::format("the server could not process this request (HTTP {})", res.status);
    Problem p = problem(res.status, detail);
    if (res.status == 413) {
      p.errors.push_back({ParamIn::kBody, "", detail,
                          fmt::format("a body of at most {} bytes", limits.max_body_bytes)});
    }
    res.set_content(problem_body(p, req.path), std::string(kProblemContentType));
    return httplib::Server::HandlerResponse::Handled;
  }));
  server.set_exception_handler([this](const httplib::Request& req, httplib::Response& res,
                                      std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    logger.error(LogLine("handler_exception").kv("path", req.path).kv("what", what).str());
    res.status = 500;
    res.set_content(problem_body(problem(500, "internal error (logged by the server)"), req.path),
                    std::string(kProblemContentType));
  });
  server.set_logger(
      [this](const httplib::Request& req, const httplib::Response& res) { log_request(req, res); });
  server.set_payload_max_length(limits.max_body_bytes);
  // A response goes out as headers and body in two writes; without
  // TCP_NODELAY the second waits for the client's delayed ACK (~40 ms).
  server.set_tcp_nodelay(true);
  // cpp-httplib's default sets SO_REUSEPORT, with which a second server on
  // the same port would bind too and silently share the traffic; only
  // SO_REUSEADDR (restart without waiting out TIME_WAIT).
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
  });
  const auto seconds = [](Millis m) { return static_cast<time_t>(m.count() / 1000); };
  const auto micros = [](Millis m) { return static_cast<time_t>(m.count() % 1000 * 1000); };
  server.set_read_timeout(seconds(limits.read_timeout), micros(limits.read_timeout));
  server.set_write_timeout(seconds(limits.write_timeout), micros(limits.write_timeout));
  server.set_keep_alive_timeout(std::max<time_t>(1, seconds(limits.keep_alive_timeout)));
  server.set_keep_alive_max_count(limits.keep_alive_max_requests);
  const int threads = limits.worker_threads;
  server.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<size_t>(threads));
  };
}

HttpServer::HttpServer(SiteService& service, const AuthConfig& auth, HttpLimits limits,
                       spdlog::logger& logger)
    : HttpServer(service, Authenticator(auth), limits, logger) {}

HttpServer::HttpServer(SiteService& service, Authenticator auth, HttpLimits limits,
                       spdlog::logger& logger)
    : impl_(std::make_unique<Impl>(service, std::move(auth), limits, logger)) {
  impl_->install();
}

HttpServer::~HttpServer() { stop(); }

Status HttpServer::bind(const std::string& host, int port) {
  if (auto st = validate(impl_->limits); !st.ok()) {
    return Error{"HTTP limits: " + st.error().message};
  }
  if (port < 0 || port > 65535) return Error{fmt::format("port {}: expected 0..65535", port)};
  int bound = port;
  if (port == 0) {
    bound = impl_->server.bind_to_any_port(host);
  } else if (!impl_->server.bind_to_port(host, port)) {
    bound = -1;
  }
  if (bound <= 0) {
    return Error{
        fmt::format("cannot listen on {}:{} (address in use, or not an address of this "
                    "host?)",
                    host, port)};
  }
  if (!impl_->server.raise_backlog(impl_->limits.listen_backlog)) {
    return Error{fmt::format("{}:{}: cannot set the listen backlog to {}", host, bound,
                             impl_->limits.listen_backlog)};
  }
  impl_->host = host;
  impl_->bound_port = bound;
  return {};
}

int HttpServer::port() const { return impl_->bound_port; }

std::string HttpServer::url() const {
  const bool v6 = impl_->host.find(':') != std::string::npos;
  return fmt::format("http://{}{}{}:{}", v6 ? "[" : "", impl_->host, v6 ? "]" : "",
                     impl_->bound_port);
}

Status HttpServer::run() {
  if (impl_->bound_port <= 0) return Error{"HttpServer::run: bind() first"};
  {
    std::lock_guard lock(impl_->run_mu);
    if (impl_->stopping) return {};
    impl_->running = true;
  }
  const bool ok = impl_->server.listen_after_bind();
  {
    std::lock_guard lock(impl_->run_mu);
    impl_->running = false;
    impl_->run_cv.notify_all();
  }
  // listen_after_bind() returns false on a clean stop() too; only report it
  // when nobody asked to stop.
  std::lock_guard lock(impl_->run_mu);
  if (!ok && !impl_->stopping) return Error{fmt::format("{}: the listener failed", url())};
  return {};
}

void HttpServer::stop() {
  {
    std::lock_guard lock(impl_->run_mu);
    impl_->stopping = true;
  }
  {
    std::lock_guard lock(impl_->streams_mu);
    impl_->streams_closed = true;
    for (auto& [id, subscription] : impl_->streams) subscription->close();
  }
  std::unique_lock lock(impl_->run_mu);
  // run() may be between setting `running` and cpp-httplib's own running
  // flag, when its stop() does nothing: ask again until run() has returned.
  while (impl_->running) {
    lock.unlock();
    impl_->server.stop();
    lock.lock();
    impl_->run_cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return !impl_->running; });
  }
}

const std::vector<RouteSpec>& HttpServer::routes() {
  static const std::vector<RouteSpec> specs = [] {
    std::vector<RouteSpec> out;
    for (const auto& def : Impl::route_defs()) out.push_back(def.spec);
    return out;
  }();
  return specs;
}

void HttpServer::set_layout_json(std::string layout) { impl_->layout_json = std::move(layout); }

uint64_t HttpServer::undeclared_responses() const { return impl_->metrics.undeclared(); }

int HttpServer::open_event_streams() const { return impl_->open_streams(); }

}  // namespace fleetpick::server
