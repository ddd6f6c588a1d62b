// Bearer-token authentication for the HTTP API.
//
// Each token has a name (what logs and the audit log show) and a role: wms,
// picker, viewer or admin. Tokens come from, in this order:
//   1. a token file named on the command line (YAML or JSON, see below);
//   2. the environment variable FLEETPICK_TOKENS: comma-separated entries
//      "role:token" or "name:role:token";
//   3. <state dir>/tokens.yaml, written by an earlier first run;
//   4. none of these: fresh random tokens (OpenSSL RAND_bytes), one per role,
//      written to <state dir>/tokens.yaml with mode 0600; a notice says where.
//
// Token file:
//   tokens:
//     - {name: wms-main, role: wms, token: "..."}
// Tokens are 16..256 characters of A-Z a-z 0-9 - . _ ~ + / =; names 1..64 of
// A-Z a-z 0-9 - . _; both unique.
//
// Secrecy: a token never appears in a log line or an error message. Logs name
// the token (its configured name) or its fingerprint, the first 12 hex digits
// of its SHA-256. Authenticator compares SHA-256 digests of the presented
// token against every configured one with a constant-time comparison and no
// early exit, so the time taken says nothing about which bytes matched.
//
// Thread safety: Authenticator is immutable after construction; its const
// members may be called concurrently. The loading functions touch files.
#pragma once

#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/result.h"
#include "fleetpick/server/site_service.h"

namespace fleetpick::server {

Result<Role> parse_role(std::string_view text);

struct TokenEntry {
  std::string name;
  Role role = Role::kViewer;
  std::string token;
  std::string picker;  // role picker only: the picker (label) it is bound to; "" = any
};

struct AuthConfig {
  std::vector<TokenEntry> tokens;
  std::string source;  // where they came from, for messages: a path or FLEETPICK_TOKENS
};

// The first 12 hex digits of the token's SHA-256.
std::string token_fingerprint(std::string_view token);

// Equal contents, in time independent of where they differ (CRYPTO_memcmp);
// different lengths compare unequal.
bool constant_time_equal(std::string_view a, std::string_view b);

// A token file's text; errors read "source:line:col: tokens[i].key: ...".
Result<AuthConfig> parse_token_file(std::string_view text, std::string_view source);
Result<AuthConfig> load_token_file(const std::string& path);
// FLEETPICK_TOKENS; errors name the entry by position, never its token.
Result<AuthConfig> parse_tokens_env(std::string_view value);

// One token per role, named after it, 32 random bytes as 64 hex digits.
Result<AuthConfig> generate_tokens();
// The YAML text of a token file holding `config`.
std::string token_file_text(const AuthConfig& config);
// Writes the file readable by its owner only (0600 from creation, never
// wider), atomically (a temporary then rename), creating the folder (0700)
// if needed.
Status write_token_file(const std::string& path, const AuthConfig& config);

struct AuthSources {
  std::optional<std::string> file;  // --tokens
  std::optional<std::string> env;   // the value of FLEETPICK_TOKENS, if set
  std::string state_dir;            // where a first run writes tokens.yaml
};

// Picks the tokens by the order above. Writes notices (a generated file and
// where it is; a token file that others may read) to `notice`, never tokens.
Result<AuthConfig> load_auth(const AuthSources& sources, std::ostream& notice);

// Every token bound to a picker names one of `pickers`; the error names the
// token entry (never its value) and the labels the site has.
Status check_picker_bindings(const AuthConfig& config, const std::vector<PickerView>& pickers);

// Which roles may call a route: a bit per Role; admin may call everything.
using RoleMask = uint8_t;
constexpr RoleMask role_bit(Role role) {
  return static_cast<RoleMask>(1u << static_cast<int>(role));
}
inline constexpr RoleMask kAnyRole = 0x0F;
inline bool role_allows(RoleMask mask, Role role) {
  return role == Role::kAdmin || (mask & role_bit(role)) != 0;
}

class Authenticator {
 public:
  // Compares two SHA-256 hex digests; replaceable so that tests can see
  // every comparison made.
  using Equal = std::function<bool(std::string_view, std::string_view)>;

  explicit Authenticator(const AuthConfig& config, Equal equal = constant_time_equal);

  enum class Failure { kNone, kMissing, kMalformed, kUnknownToken };
  struct Outcome {
    std::optional<Caller> caller;  // set when authenticated
    Failure failure = Failure::kNone;
    std::string fingerprint;  // of the presented token, "" if none
  };

  // From the Authorization header's value (nullopt: no header). Expects
  // "Bearer <token>" (the scheme case-insensitive).
  Outcome authenticate(const std::optional<std::string>& authorization) const;

  size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    std::string digest;  // SHA-256 hex of the token
    Caller caller;
  };
  std::vector<Entry> entries_;
  Equal equal_;
};

}  // namespace fleetpick::server
