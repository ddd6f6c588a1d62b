// The HTTP/JSON API of `fleetpick serve` on cpp-httplib (docs/server.md,
// "HTTP API", says why that library). Transport only: each route
// authenticates the caller, checks its role, parses and validates the whole
// request (json_io.h), calls one SiteService method and renders the reply;
// every error is application/problem+json (problem.h).
//
// The route table (routes()) is data: method, OpenAPI path template,
// operationId, the roles that may call it, the query parameters it takes
// and every status it can answer. A query parameter the route does not take,
// or one given twice, is a 400 naming it (before the body is looked at), so
// that a misspelt ?stat=queued is not silently a list of everything. The
// two HTML screens (any_query) take whatever a browser adds.
// The server answers nothing else: a status a route does not declare is
// logged, counted (fleetpick_http_undeclared_responses_total) and replaced
// by a 500, so the table is the truth the OpenAPI test checks the document
// (docs/api/openapi.yaml, served at /v1/openapi.yaml) against.
//
// Threads: cpp-httplib serves each connection on one thread of a fixed pool
// (HttpLimits::worker_threads), for as long as the connection lives: an
// event stream, and a keep-alive connection between its requests, hold
// their thread. So at most max_event_streams streams are served (more get
// 503), and clients that keep more connections open than there are threads
// left queue behind them (docs/server.md, "Threads and limits").
//
// Lifetime: bind(), then run() (blocks, usually on its own thread) until
// stop() from any thread. stop() ends the event streams, closes the
// listening socket and returns once run() has returned, so the server can
// then be destroyed; in-flight requests finish first, idle keep-alive
// connections may hold it for up to keep_alive_timeout. The SiteService and
// logger must outlive the server.
#pragma once

#include <spdlog/spdlog.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/core/time.h"
#include "fleetpick/server/auth.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

struct HttpLimits {
  size_t max_body_bytes = size_t{1} << 20;  // larger bodies get 413
  // A connection holds its thread while it lives (idle keep-alive time
  // included), so the pool is what a site's clients may keep open at once.
  int worker_threads = 64;
  int max_event_streams = 16;  // must leave worker threads for requests
  Millis read_timeout{5'000};
  Millis write_timeout{5'000};  // a stalled event-stream client is dropped after this
  Millis keep_alive_timeout{5'000};
  size_t keep_alive_max_requests = 1000;
  Millis event_heartbeat{15'000};  // an SSE comment when no event came for this long
  int listen_backlog = 1024;       // cpp-httplib's own is 5 (capped by net.core.somaxconn)
};

// Ok, or an error naming the first bad limit and its range.
Status validate(const HttpLimits& limits);

struct RouteSpec {
  std::string method;        // GET, POST, PUT, PATCH, DELETE
  std::string path;          // OpenAPI path template: /v1/orders/{order_id}
  std::string operation_id;  // as in the OpenAPI document
  RoleMask roles = 0;        // 0: public (no token); admin may call every route
  bool body = false;         // takes a JSON body
  bool body_optional = false;
  bool stream = false;             // a long-lived response (server-sent events)
  std::vector<int> statuses;       // every status it can answer, ascending
  std::vector<std::string> query;  // the query parameters it takes, each at most once
  bool any_query = false;          // a page for a browser: any query is let through
};

// True if `path` matches the template (each "{name}" one non-empty segment);
// fills params with name -> value.
bool match_path(std::string_view path_template, std::string_view path,
                std::vector<std::pair<std::string, std::string>>* params = nullptr);

class HttpServer {
 public:
  HttpServer(SiteService& service, const AuthConfig& auth, HttpLimits limits,
             spdlog::logger& logger);
  // For tests: an Authenticator with an instrumented comparison.
  HttpServer(SiteService& service, Authenticator auth, HttpLimits limits, spdlog::logger& logger);
  ~HttpServer();  // stop()s
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds the listening socket; port 0 picks a free one (read it from
  // port()). Errors name host and port.
  Status bind(const std::string& host, int port);
  int port() const;
  // "http://host:port"
  std::string url() const;

  // Serves until stop(). REQUIRES: bind() succeeded. Returns an error if the
  // server could not listen.
  Status run();
  void stop();

  static const std::vector<RouteSpec>& routes();

  // The site layout the dashboard draws (GET /v1/layout): a JSON object in
  // the report data's layout format (docs/report-data.md), which the app
  // builds (report::layout_json). Unset: the route answers 404.
  // REQUIRES: called before run().
  void set_layout_json(std::string layout);

  // Responses replaced by a 500 because their route does not declare them.
  uint64_t undeclared_responses() const;
  int open_event_streams() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fleetpick::server
