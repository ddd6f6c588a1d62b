// A stand-in server binary for the harness test (serve_process_test.cpp):
// the HTTP layer over the recording test double, started the way `fleetpick
// serve` is meant to start (tokens from FLEETPICK_TOKENS, port 0, the
// "listening on" line, SIGTERM for a clean stop). Not the real runtime.
//   fake_serve                 serve until SIGTERM/SIGINT
//   fake_serve --silent        serve, but never print the ready line
//   fake_serve --exit-early N  print to stderr and exit N before listening
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <thread>

#include "fake_site_service.h"
#include "fleetpick/server/auth.h"
#include "fleetpick/server/http_server.h"
#include "fleetpick/server/log.h"

int main(int argc, char** argv) {
  using namespace fleetpick::server;
  bool silent = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--silent") == 0) silent = true;
    if (std::strcmp(argv[i], "--exit-early") == 0 && i + 1 < argc) {
      std::fprintf(stderr, "fake_serve: exiting early as asked\n");
      return std::atoi(argv[i + 1]);
    }
  }
  // Signals go to one thread that stops the server: blocked here before any
  // other thread exists, so every thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  const char* env = std::getenv("FLEETPICK_TOKENS");
  auto auth = parse_tokens_env(env ? env : "viewer:fake-serve-viewer-token");
  if (!auth.ok()) {
    std::fprintf(stderr, "fake_serve: %s\n", auth.error().message.c_str());
    return 2;
  }
  auto logger = make_stderr_logger("fake_serve");
  testing::RecordingSiteService site;
  HttpServer server(site, *auth, HttpLimits{}, *logger);
  if (auto st = server.bind("127.0.0.1", 0); !st.ok()) {
    std::fprintf(stderr, "fake_serve: %s\n", st.error().message.c_str());
    return 1;
  }
  std::thread stopper([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    server.stop();
  });
  if (!silent) {
    std::printf("fake_serve: listening on %s\n", server.url().c_str());
    std::fflush(stdout);
  }
  const auto st = server.run();
  // run() returns only after stop(), which the stopper thread called.
  stopper.join();
  if (!st.ok()) {
    std::fprintf(stderr, "fake_serve: %s\n", st.error().message.c_str());
    return 1;
  }
  return 0;
}
