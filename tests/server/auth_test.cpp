// Bearer tokens: sources and their errors, first-run generation (0600),
// the constant-time comparison against every token, 401/403 over HTTP, and
// that no token ever reaches a log line.
#include "fleetpick/server/auth.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "fake_site_service.h"
#include "fleetpick/core/sha256.h"
#include "loopback.h"
#include "warehouse/temp_dir.h"

namespace fleetpick::server::testing {
namespace {

using fleetpick::testing::TempDir;

mode_t mode_of(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  return st.st_mode & 0777;
}

TEST(AuthConfig, ParsesYamlAndJsonTokenFiles) {
  const auto yaml = parse_token_file(
      "tokens:\n  - {name: wms-main, role: wms, token: abcdefghijklmnop1}\n"
      "  - name: ops\n    role: admin\n    token: \"abcdefghijklmnop2\"\n",
      "tokens.yaml");
  ASSERT_TRUE(yaml.ok()) << yaml.error().message;
  ASSERT_EQ(yaml->tokens.size(), 2u);
  EXPECT_EQ(yaml->tokens[1].role, Role::kAdmin);
  EXPECT_EQ(yaml->tokens[1].token, "abcdefghijklmnop2");

  const auto json = parse_token_file(
      R"({"tokens": [{"name": "tablet", "role": "picker", "token": "abcdefghijklmnop3"}]})",
      "tokens.json");
  ASSERT_TRUE(json.ok()) << json.error().message;
  EXPECT_EQ(json->tokens[0].role, Role::kPicker);
}

TEST(AuthConfig, FileErrorsNameTheKeyButNeverTheToken) {
  const std::string secret = "s3cret-but-short";  // 16 characters: long enough
  const struct {
    std::string text, expect;
  } cases[] = {
      {"tokens:\n  - {name: a, role: wms, token: tiny-s3cret}\n",
       "tokens[0].token: expected 16..256"},
      {"tokens:\n  - {name: a, role: root, token: " + secret + "}\n",
       "tokens[0].role: unknown role 'root'"},
      {"tokens:\n  - {name: a, role: wms}\n", "tokens[0].token"},
      {"tokens:\n  - {name: a, role: wms, token: " + secret + ", extra: 1}\n", "extra"},
      {"tokens:\n  - {name: a, role: wms, token: " + secret +
           "}\n  - {name: a, role: viewer, token: " + secret + "x}\n",
       "the name is used twice"},
      {"tokens:\n  - {name: a, role: wms, token: " + secret +
           "}\n  - {name: b, role: viewer, token: " + secret + "}\n",
       "the same token is configured twice"},
      {"tokens: []\n", "no tokens"},
      {"tokens:\n  - {name: a, role: wms, token: \"" + secret + " with space\"}\n",
       "only the characters"},
      {"tokens:\n  - {name: a, role: wms, token: " + secret + ", picker: P07}\n",
       "t.yaml:2:59: tokens[0].picker: only a picker token is bound to a picker; this one's role "
       "is wms"},
      {"tokens:\n  - {name: a, role: picker, token: " + secret + ", picker: \"P 7\"}\n",
       "tokens[0].picker: expected a picker's label (1..64 characters of A-Z a-z 0-9 - . _), got "
       "'P 7'"},
      {"tokens:\n  - {name: a, role: picker, token: " + secret + ", picker: [P07]}\n",
       "tokens[0].picker: expected a picker's label, e.g. P07"},
  };
  for (const auto& c : cases) {
    const auto r = parse_token_file(c.text, "t.yaml");
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.error().message.find(c.expect), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.find("s3cret"), std::string::npos) << r.error().message;
    EXPECT_EQ(r.error().message.rfind("t.yaml", 0), 0u) << r.error().message;
  }
}

TEST(AuthConfig, EnvironmentEntries) {
  const auto env = parse_tokens_env("wms:abcdefghijklmnop1, ops:admin:abcdefghijklmnop2");
  ASSERT_TRUE(env.ok()) << env.error().message;
  ASSERT_EQ(env->tokens.size(), 2u);
  EXPECT_EQ(env->tokens[0].name, "wms-env-1");
  EXPECT_EQ(env->tokens[1].name, "ops");
  EXPECT_EQ(env->tokens[1].role, Role::kAdmin);

  for (const char* bad :
       {"wms", "boss:abcdefghijklmnop1", "wms:short-s3cret", "a:b:c:abcdefghijklmnop1", "",
        "a:wms@P07:abcdefghijklmnop1", "a:picker@:abcdefghijklmnop1"}) {
    const auto r = parse_tokens_env(bad);
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.error().message.rfind("FLEETPICK_TOKENS entry", 0), 0u) << r.error().message;
    EXPECT_EQ(r.error().message.find("s3cret"), std::string::npos);
    EXPECT_EQ(r.error().message.find("abcdefghijklmnop1"), std::string::npos);
  }
}

// A picker token may be bound to one picker (its label): in a file with the
// key `picker`, in FLEETPICK_TOKENS as the role picker@LABEL; the binding
// survives the file's text, reaches the Caller, and must name a picker of
// the site.
TEST(AuthConfig, APickerTokenMayBeBoundToOnePicker) {
  const auto file = parse_token_file(
      "tokens:\n  - {name: tablet-7, role: picker, token: abcdefghijklmnop1, picker: P07}\n"
      "  - {name: shared, role: picker, token: abcdefghijklmnop2}\n",
      "tokens.yaml");
  ASSERT_TRUE(file.ok()) << file.error().message;
  EXPECT_EQ(file->tokens[0].picker, "P07");
  EXPECT_EQ(file->tokens[1].picker, "");
  const auto again = parse_token_file(token_file_text(*file), "again.yaml");
  ASSERT_TRUE(again.ok()) << again.error().message;
  EXPECT_EQ(again->tokens[0].picker, "P07");
  const Authenticator auth(*file);
  const auto outcome = auth.authenticate(std::string("Bearer abcdefghijklmnop1"));
  ASSERT_TRUE(outcome.caller) << "the bound token is accepted";
  EXPECT_EQ(outcome.caller->picker, "P07");
  EXPECT_EQ(outcome.caller->role, Role::kPicker);

  const auto env = parse_tokens_env("tablet-7:picker@P07:abcdefghijklmnop1");
  ASSERT_TRUE(env.ok()) << env.error().message;
  EXPECT_EQ(env->tokens[0].role, Role::kPicker);
  EXPECT_EQ(env->tokens[0].picker, "P07");

  // (Bindings the files and the environment refuse: with the other
  // errors, in FileErrorsNameTheKeyButNeverTheToken and EnvironmentEntries.)

  std::vector<PickerView> pickers(3);
  for (size_t i = 0; i < pickers.size(); ++i) pickers[i].label = "P0" + std::to_string(i + 1);
  EXPECT_FALSE(check_picker_bindings(*file, pickers).ok());
  EXPECT_EQ(check_picker_bindings(*file, pickers).error().message,
            "tokens.yaml: token 1 ('tablet-7'): bound to picker 'P07', which the site does not "
            "have; expected one of its pickers (P01 to P03)");
  pickers.resize(7);
  for (size_t i = 3; i < pickers.size(); ++i) pickers[i].label = "P0" + std::to_string(i + 1);
  EXPECT_TRUE(check_picker_bindings(*file, pickers).ok());
}

TEST(AuthConfig, FirstRunGeneratesAPrivateFileAndSaysWhere) {
  TempDir dir;
  const std::string state = dir.file("state");
  std::ostringstream notice;
  const auto first = load_auth(AuthSources{std::nullopt, std::nullopt, state}, notice);
  ASSERT_TRUE(first.ok()) << first.error().message;
  const std::string path = state + "/tokens.yaml";
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ(mode_of(path), 0600u);
  ASSERT_EQ(first->tokens.size(), 4u);
  std::set<Role> roles;
  for (const auto& t : first->tokens) {
    roles.insert(t.role);
    EXPECT_EQ(t.token.size(), 64u);
    EXPECT_EQ(notice.str().find(t.token), std::string::npos) << "the notice must not show tokens";
  }
  EXPECT_EQ(roles.size(), 4u);
  EXPECT_NE(notice.str().find(path), std::string::npos) << notice.str();
  EXPECT_NE(notice.str().find("generated"), std::string::npos);
  // No temporary left beside it.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(state), {}), 1);

  // The next run reads the same tokens, and generates nothing.
  std::ostringstream again;
  const auto second = load_auth(AuthSources{std::nullopt, std::nullopt, state}, again);
  ASSERT_TRUE(second.ok()) << second.error().message;
  ASSERT_EQ(second->tokens.size(), 4u);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(second->tokens[i].token, first->tokens[i].token);
  EXPECT_EQ(again.str(), "");

  // Two generations differ (they are random, not derived).
  TempDir other;
  std::ostringstream ignored;
  const auto third = load_auth(AuthSources{std::nullopt, std::nullopt, other.path()}, ignored);
  ASSERT_TRUE(third.ok());
  EXPECT_NE(third->tokens[0].token, first->tokens[0].token);
}

TEST(AuthConfig, TokenFileIs0600WhateverTheUmask) {
  TempDir dir;
  const mode_t old = ::umask(0);
  const Status st = write_token_file(dir.file("t.yaml"), Tokens::config());
  ::umask(old);
  ASSERT_TRUE(st.ok()) << st.error().message;
  EXPECT_EQ(mode_of(dir.file("t.yaml")), 0600u);
  const auto back = load_token_file(dir.file("t.yaml"));
  ASSERT_TRUE(back.ok()) << back.error().message;
  ASSERT_EQ(back->tokens.size(), Tokens::config().tokens.size());
  EXPECT_EQ(back->tokens.back().token, Tokens::kAdmin);
}

TEST(AuthConfig, SourcesInOrderAndAWarningForAReadableFile) {
  TempDir dir;
  const std::string file =
      dir.write("mine.yaml", "tokens:\n  - {name: f, role: viewer, token: from-the-file-0001}\n");
  ::chmod(file.c_str(), 0644);
  std::ostringstream notice;
  const auto from_file =
      load_auth(AuthSources{file, "wms:from-the-env-00001", dir.file("state")}, notice);
  ASSERT_TRUE(from_file.ok()) << from_file.error().message;
  EXPECT_EQ(from_file->tokens[0].name, "f");
  EXPECT_NE(notice.str().find("readable by others"), std::string::npos) << notice.str();

  std::ostringstream quiet;
  const auto from_env =
      load_auth(AuthSources{std::nullopt, "wms:from-the-env-00001", dir.file("state")}, quiet);
  ASSERT_TRUE(from_env.ok());
  EXPECT_EQ(from_env->tokens[0].role, Role::kWms);
  EXPECT_FALSE(std::filesystem::exists(dir.file("state")));  // nothing generated

  const auto missing =
      load_auth(AuthSources{dir.file("nope.yaml"), std::nullopt, dir.path()}, quiet);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("nope.yaml"), std::string::npos);
}

TEST(Authenticator, ConstantTimeEqual) {
  EXPECT_TRUE(constant_time_equal("abc", "abc"));
  EXPECT_FALSE(constant_time_equal("abc", "abd"));
  EXPECT_FALSE(constant_time_equal("abc", "abcd"));
  EXPECT_TRUE(constant_time_equal("", ""));
}

TEST(Authenticator, ComparesDigestsAgainstEveryTokenWithoutEarlyExit) {
  std::vector<std::pair<std::string, std::string>> compared;
  std::mutex mu;
  const Authenticator auth(Tokens::config(), [&](std::string_view a, std::string_view b) {
    std::lock_guard lock(mu);
    compared.emplace_back(a, b);
    return constant_time_equal(a, b);
  });
  // The first configured token matches at once; the others are compared all
  // the same.
  const auto ok = auth.authenticate(std::string("Bearer ") + Tokens::kWms);
  ASSERT_TRUE(ok.caller);
  EXPECT_EQ(ok.caller->name, "wms-main");
  EXPECT_EQ(ok.caller->role, Role::kWms);
  ASSERT_EQ(compared.size(), Tokens::config().tokens.size());
  for (const auto& [a, b] : compared) {
    EXPECT_EQ(a, sha256_hex(Tokens::kWms)) << "the presented token is hashed, never compared raw";
    EXPECT_EQ(b.size(), 64u);
  }
  compared.clear();
  const auto bad = auth.authenticate(std::string("Bearer not-a-configured-token"));
  EXPECT_FALSE(bad.caller);
  EXPECT_EQ(bad.failure, Authenticator::Failure::kUnknownToken);
  EXPECT_EQ(bad.fingerprint, token_fingerprint("not-a-configured-token"));
  EXPECT_EQ(compared.size(), Tokens::config().tokens.size());

  compared.clear();
  EXPECT_EQ(auth.authenticate(std::nullopt).failure, Authenticator::Failure::kMissing);
  EXPECT_EQ(auth.authenticate(std::string("Basic dXNlcjpwdw==")).failure,
            Authenticator::Failure::kMalformed);
  EXPECT_EQ(auth.authenticate(std::string("Bearer ")).failure, Authenticator::Failure::kMalformed);
  EXPECT_TRUE(compared.empty());
  EXPECT_TRUE(auth.authenticate(std::string("bearer  ") + Tokens::kAdmin).caller);
}

TEST(AuthHttp, UnauthorizedForbiddenAndAdminEverywhere) {
  RecordingSiteService site;
  std::atomic<int> comparisons{0};
  LoopbackServer server(site, {}, [&](std::string_view a, std::string_view b) {
    ++comparisons;
    return constant_time_equal(a, b);
  });

  const HttpReply none = server.request("GET", "/v1/robots", nullptr);
  EXPECT_EQ(none.status, 401);
  EXPECT_EQ(none.header("WWW-Authenticate"), "Bearer realm=\"fleetpick\"");
  EXPECT_EQ(none.header("Content-Type"), "application/problem+json");
  EXPECT_EQ(none.json()["type"], "urn:fleetpick:problem:unauthorized");

  const HttpReply wrong = server.request("GET", "/v1/robots", "an-unknown-token-1234567");
  EXPECT_EQ(wrong.status, 401);
  EXPECT_EQ(wrong.header("WWW-Authenticate"),
            "Bearer realm=\"fleetpick\", error=\"invalid_token\"");
  EXPECT_EQ(comparisons.load(), static_cast<int>(Tokens::config().tokens.size()))
      << "the server authenticates through the given comparison";

  const HttpReply viewer = server.request("POST", "/v1/orders", Tokens::kViewer, "{}");
  EXPECT_EQ(viewer.status, 403);
  EXPECT_EQ(viewer.header("Content-Type"), "application/problem+json");
  EXPECT_NE(viewer.json()["detail"].get<std::string>().find("role viewer"), std::string::npos);
  EXPECT_NE(viewer.json()["detail"].get<std::string>().find("allowed: wms, admin"),
            std::string::npos);
  EXPECT_EQ(server.request("POST", "/v1/robots/0/pause", Tokens::kPicker).status, 403);
  EXPECT_EQ(server.request("POST", "/v1/robots/0/pause", Tokens::kWms).status, 403);
  EXPECT_EQ(server.request("GET", "/v1/pickers/0/task", Tokens::kWms).status, 403);
  EXPECT_EQ(
      server.request("PATCH", "/v1/settings/dwell", Tokens::kViewer, R"({"max_dwell_ms":5000})")
          .status,
      403);
  EXPECT_TRUE(site.calls().empty()) << "refused requests reach nothing";

  // Admin may call every route.
  EXPECT_EQ(server.request("POST", "/v1/robots/0/pause", Tokens::kAdmin).status, 200);
  EXPECT_EQ(server
                .request("POST", "/v1/orders", Tokens::kAdmin,
                         R"({"external_id":"A","lines":[{"sku":"SKU-1","quantity":1}]})",
                         "application/json", {{"Idempotency-Key", "a"}})
                .status,
            201);
  EXPECT_EQ(server.request("POST", "/v1/pickers/1/session", Tokens::kAdmin, "").status, 201);
  // Every role reads.
  for (const char* token : {Tokens::kWms, Tokens::kPicker, Tokens::kViewer, Tokens::kAdmin}) {
    EXPECT_EQ(server.request("GET", "/v1/kpis", token).status, 200) << token;
  }
  EXPECT_EQ(server.server().undeclared_responses(), 0u);
}

TEST(AuthHttp, TokensNeverReachTheLog) {
  RecordingSiteService site;
  LoopbackServer server(site);
  const std::string unknown = "unknown-token-zzzzzzzzzzzz";
  server.request("GET", "/v1/robots", Tokens::kViewer);
  server.request("POST", "/v1/orders", Tokens::kWms,
                 R"({"external_id":"A","lines":[{"sku":"SKU-1","quantity":1}]})",
                 "application/json", {{"Idempotency-Key", "a"}});
  server.request("GET", "/v1/robots", unknown.c_str());
  server.request("POST", "/v1/robots/0/pause", Tokens::kPicker);
  // Tokens in places a careless logger might echo: the path and the body.
  server.request("GET", std::string("/v1/orders/") + Tokens::kAdmin, Tokens::kAdmin);
  server.request("POST", "/v1/orders", Tokens::kWms, std::string("{\"x\":\"") + Tokens::kPicker,
                 "application/json", {{"Idempotency-Key", Tokens::kViewer}});
  server.stop();  // every request logged

  const std::string log = server.log().text();
  ASSERT_FALSE(log.empty());
  for (const std::string& token :
       {std::string(Tokens::kWms), std::string(Tokens::kPicker), std::string(Tokens::kViewer),
        std::string(Tokens::kAdmin), unknown}) {
    EXPECT_EQ(log.find(token), std::string::npos) << token << " is in the log:\n" << log;
  }
  EXPECT_NE(log.find("role=viewer caller=wallboard"), std::string::npos) << log;
  EXPECT_NE(log.find("role=- caller=- token_fp=" + token_fingerprint(unknown)), std::string::npos)
      << log;
  EXPECT_NE(log.find("event=request method=POST route=/v1/robots/{robot_id}/pause status=403"),
            std::string::npos)
      << log;
}

}  // namespace
}  // namespace fleetpick::server::testing
