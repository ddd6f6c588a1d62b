// In-process HTTP tests: an HttpServer on 127.0.0.1 and a port the OS picks,
// serving on its own thread, with one token per role and a logger whose
// lines the test can read. Requests go over real loopback sockets through
// cpp-httplib's client.
#pragma once

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "fleetpick/server/auth.h"
#include "fleetpick/server/http_server.h"
#include "fleetpick/server/log.h"

namespace fleetpick::server::testing {

// Keeps every formatted line.
class CapturingSink : public spdlog::sinks::base_sink<std::mutex> {
 public:
  std::vector<std::string> lines() {
    std::lock_guard lock(mutex_);
    return lines_;
  }
  std::string text() {
    std::string all;
    for (const auto& line : lines()) all += line;
    return all;
  }

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t formatted;
    formatter_->format(msg, formatted);
    lines_.push_back(fmt::to_string(formatted));
  }
  void flush_() override {}

 private:
  std::vector<std::string> lines_;
};

struct Tokens {
  static constexpr const char* kWms = "wms-token-0123456789abcdef";
  static constexpr const char* kPicker = "picker-token-0123456789abcdef";
  static constexpr const char* kViewer = "viewer-token-0123456789abcdef";
  static constexpr const char* kAdmin = "admin-token-0123456789abcdef";
  // A picker token bound to picker P2 (the double's picker 1), and one bound
  // to a picker the double does not have (serve refuses to start so).
  static constexpr const char* kBoundPicker = "tablet-2-token-0123456789abcdef";
  static constexpr const char* kBoundToNobody = "tablet-9-token-0123456789abcdef";
  static AuthConfig config() {
    return AuthConfig{{{"wms-main", Role::kWms, kWms, ""},
                       {"picker-tablet", Role::kPicker, kPicker, ""},
                       {"tablet-2", Role::kPicker, kBoundPicker, "P2"},
                       {"tablet-9", Role::kPicker, kBoundToNobody, "P9"},
                       {"wallboard", Role::kViewer, kViewer, ""},
                       {"ops", Role::kAdmin, kAdmin, ""}},
                      "test"};
  }
};

struct HttpReply {
  int status = 0;  // 0: no reply (connection error)
  std::string body;
  httplib::Headers headers;
  std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
  nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
};

class LoopbackServer {
 public:
  LoopbackServer(SiteService& service, HttpLimits limits = {},
                 Authenticator::Equal equal = constant_time_equal)
      : sink_(std::make_shared<CapturingSink>()),
        logger_(std::make_shared<spdlog::logger>("http-test", sink_)) {
    apply_log_format(*logger_);
    logger_->set_level(spdlog::level::debug);
    server_ = std::make_unique<HttpServer>(
        service, Authenticator(Tokens::config(), std::move(equal)), limits, *logger_);
    const Status bound = server_->bind("127.0.0.1", 0);
    EXPECT_TRUE(bound.ok()) << bound.error().message;
    thread_ = std::thread([this] {
      const Status st = server_->run();
      EXPECT_TRUE(st.ok()) << st.error().message;
    });
  }
  ~LoopbackServer() { stop(); }

  void stop() {
    if (!thread_.joinable()) return;
    server_->stop();
    thread_.join();
  }

  int port() const { return server_->port(); }
  HttpServer& server() { return *server_; }

  // Sends `request` byte for byte (what cpp-httplib's client would not: no
  // Content-Length, say) and returns what came back until the server closed
  // the connection or 10 s passed; "" if it could not connect.
  std::string raw(const std::string& request) const {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return "";
    timeval timeout{10, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port()));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    std::string reply;
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0 &&
        ::send(fd, request.data(), request.size(), MSG_NOSIGNAL) ==
            static_cast<ssize_t>(request.size())) {
      char buffer[4096];
      for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;)
        reply.append(buffer, static_cast<size_t>(n));
    }
    ::close(fd);
    return reply;
  }
  CapturingSink& log() { return *sink_; }

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port());
    c.set_connection_timeout(std::chrono::seconds(5));
    c.set_read_timeout(std::chrono::seconds(10));
    return c;
  }

  // One request; token nullptr sends no Authorization header.
  HttpReply request(const std::string& method, const std::string& path, const char* token,
                    const std::string& body = "",
                    const std::string& content_type = "application/json",
                    httplib::Headers headers = {}) const {
    httplib::Client c = client();
    if (token != nullptr) headers.emplace("Authorization", std::string("Bearer ") + token);
    httplib::Result r = [&] {
      if (method == "GET") return c.Get(path, headers);
      if (method == "POST") return c.Post(path, headers, body, content_type);
      if (method == "PUT") return c.Put(path, headers, body, content_type);
      if (method == "PATCH") return c.Patch(path, headers, body, content_type);
      if (method == "DELETE") return c.Delete(path, headers, body, content_type);
      return c.Options(path, headers);
    }();
    HttpReply reply;
    if (!r) return reply;
    reply.status = r->status;
    reply.body = r->body;
    reply.headers = r->headers;
    return reply;
  }

 private:
  std::shared_ptr<CapturingSink> sink_;
  std::shared_ptr<spdlog::logger> logger_;
  std::unique_ptr<HttpServer> server_;
  std::thread thread_;
};

}  // namespace fleetpick::server::testing
