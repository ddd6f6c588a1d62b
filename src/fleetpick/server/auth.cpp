#include "fleetpick/server/auth.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "fleetpick/config/yaml.h"
#include "fleetpick/core/safe_file.h"
#include "fleetpick/core/sha256.h"

namespace fleetpick::server {

namespace {

constexpr std::array<Role, 4> kRoles = {Role::kWms, Role::kPicker, Role::kViewer, Role::kAdmin};
constexpr size_t kMinTokenLength = 16;
constexpr size_t kMaxTokenLength = 256;

bool token_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
         std::string_view("-._~+/=").find(c) != std::string_view::npos;
}

bool name_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '.' || c == '_';
}

// Why a token is not acceptable, or "" — without echoing it.
std::string token_problem(std::string_view token) {
  if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength) {
    return fmt::format("expected {}..{} characters, got {}", kMinTokenLength, kMaxTokenLength,
                       token.size());
  }
  if (!std::all_of(token.begin(), token.end(), token_char)) {
    return "expected only the characters A-Z a-z 0-9 - . _ ~ + / =";
  }
  return "";
}

// Token names and the picker labels tokens are bound to: 1..64 of name_char.
bool plain_name(std::string_view text) {
  return !text.empty() && text.size() <= 64 && std::all_of(text.begin(), text.end(), name_char);
}

std::string name_problem(std::string_view name) {
  if (!plain_name(name)) {
    return fmt::format("expected 1..64 characters of A-Z a-z 0-9 - . _, got '{}'", name);
  }
  return "";
}

// Why `label` cannot name a picker a token is bound to, or "".
std::string label_problem(std::string_view label) {
  if (!plain_name(label))
    return fmt::format(
        "expected a picker's label (1..64 characters of A-Z a-z 0-9 - . _), got '{}'", label);
  return "";
}

// Unique names and tokens, at least one token.
Status check_config(const AuthConfig& config) {
  if (config.tokens.empty())
    return Error{fmt::format("{}: no tokens: expected at least one", config.source)};
  std::set<std::string> names, tokens;
  for (size_t i = 0; i < config.tokens.size(); ++i) {
    const TokenEntry& t = config.tokens[i];
    if (!names.insert(t.name).second) {
      return Error{fmt::format("{}: token {} ('{}'): the name is used twice; expected unique names",
                               config.source, i + 1, t.name)};
    }
    if (!tokens.insert(t.token).second) {
      return Error{
          fmt::format("{}: token {} ('{}'): the same token is configured twice; "
                      "expected one token per entry",
                      config.source, i + 1, t.name)};
    }
  }
  return {};
}

std::string errno_text(int err) { return std::strerror(err); }

std::string hex(const unsigned char* bytes, size_t n) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    out += kHex[bytes[i] >> 4];
    out += kHex[bytes[i] & 0xf];
  }
  return out;
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

}  // namespace

Result<Role> parse_role(std::string_view text) {
  for (const Role role : kRoles) {
    if (to_string(role) == text) return role;
  }
  return Error{fmt::format("unknown role '{}': expected one of wms, picker, viewer, admin", text)};
}

std::string token_fingerprint(std::string_view token) { return sha256_hex(token).substr(0, 12); }

bool constant_time_equal(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

Result<AuthConfig> parse_token_file(std::string_view text, std::string_view source) {
  auto doc = yaml::parse(text, source);
  if (!doc.ok()) return doc.error();
  if (!doc->IsMap()) {
    return yaml::error_at(source, *doc, "", "expected a map with the key 'tokens'");
  }
  if (auto st = yaml::check_keys(source, *doc, "", {"tokens"}); !st.ok()) return st.error();
  auto list = yaml::required(source, *doc, "", "tokens");
  if (!list.ok()) return list.error();
  if (!list->IsSequence()) {
    return yaml::error_at(source, *list, "tokens",
                          "expected a list of {name, role, token}, got " + yaml::describe(*list));
  }
  AuthConfig config;
  config.source = std::string(source);
  for (size_t i = 0; i < list->size(); ++i) {
    const YAML::Node entry = (*list)[i];
    const std::string key = yaml::index("tokens", i);
    if (!entry.IsMap()) {
      return yaml::error_at(source, entry, key, "expected a map {name, role, token}");
    }
    if (auto st = yaml::check_keys(source, entry, key, {"name", "role", "token", "picker"});
        !st.ok()) {
      return st.error();
    }
    TokenEntry t;
    for (const char* field : {"name", "role", "token"}) {
      auto node = yaml::required(source, entry, key, field);
      if (!node.ok()) return node.error();
      const std::string field_key = yaml::join(key, field);
      // Not yaml::string: its errors quote the value, and a token must not
      // appear in a message.
      if (!node->IsScalar()) {
        return yaml::error_at(source, *node, field_key, "expected a string");
      }
      const std::string value = node->Scalar();
      if (std::string_view(field) == "name") {
        if (auto p = name_problem(value); !p.empty())
          return yaml::error_at(source, *node, field_key, p);
        t.name = value;
      } else if (std::string_view(field) == "role") {
        auto role = parse_role(value);
        if (!role.ok()) return yaml::error_at(source, *node, field_key, role.error().message);
        t.role = *role;
      } else {
        if (auto p = token_problem(value); !p.empty())
          return yaml::error_at(source, *node, field_key, p);
        t.token = value;
      }
    }
    if (const YAML::Node picker = entry["picker"]; picker) {
      const std::string picker_key = yaml::join(key, "picker");
      if (!picker.IsScalar())
        return yaml::error_at(source, picker, picker_key, "expected a picker's label, e.g. P07");
      if (t.role != Role::kPicker)
        return yaml::error_at(source, picker, picker_key,
                              fmt::format("only a picker token is bound to a picker; this one's "
                                          "role is {}",
                                          to_string(t.role)));
      if (auto p = label_problem(picker.Scalar()); !p.empty())
        return yaml::error_at(source, picker, picker_key, p);
      t.picker = picker.Scalar();
    }
    config.tokens.push_back(std::move(t));
  }
  if (auto st = check_config(config); !st.ok()) return st.error();
  return config;
}

Result<AuthConfig> load_token_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error{fmt::format("{}: cannot read the token file: {}", path, errno_text(errno))};
  std::ostringstream text;
  text << in.rdbuf();
  return parse_token_file(text.str(), path);
}

Result<AuthConfig> parse_tokens_env(std::string_view value) {
  AuthConfig config;
  config.source = "FLEETPICK_TOKENS";
  size_t index = 0;
  while (!value.empty() || index == 0) {
    ++index;
    const size_t comma = value.find(',');
    std::string_view entry = value.substr(0, comma);
    value = comma == std::string_view::npos ? std::string_view() : value.substr(comma + 1);
    while (!entry.empty() && entry.front() == ' ') entry.remove_prefix(1);
    while (!entry.empty() && entry.back() == ' ') entry.remove_suffix(1);
    std::vector<std::string_view> parts;
    for (size_t start = 0;;) {
      const size_t colon = entry.find(':', start);
      parts.push_back(entry.substr(start, colon - start));
      if (colon == std::string_view::npos) break;
      start = colon + 1;
    }
    const auto fail = [&](std::string_view what) {
      return Error{fmt::format("FLEETPICK_TOKENS entry {}: {}", index, what)};
    };
    if (parts.size() != 2 && parts.size() != 3) {
      return fail(
          "expected role:token or name:role:token, the role picker@LABEL for a token bound to "
          "one picker (entries separated by commas)");
    }
    TokenEntry t;
    std::string_view role_text = parts[parts.size() - 2];
    if (const size_t at = role_text.find('@'); at != std::string_view::npos) {
      if (role_text.substr(0, at) != to_string(Role::kPicker))
        return fail(fmt::format(
            "role '{}': only a picker token is bound to a picker (picker@LABEL)", role_text));
      if (auto p = label_problem(role_text.substr(at + 1)); !p.empty()) return fail("picker: " + p);
      t.picker = std::string(role_text.substr(at + 1));
      role_text = role_text.substr(0, at);
    }
    auto role = parse_role(role_text);
    if (!role.ok()) return fail(role.error().message);
    t.role = *role;
    t.name = parts.size() == 3 ? std::string(parts[0]) : fmt::format("{}-env-{}", role_text, index);
    if (auto p = name_problem(t.name); !p.empty()) return fail("name: " + p);
    t.token = std::string(parts.back());
    if (auto p = token_problem(t.token); !p.empty()) return fail("token: " + p);
    config.tokens.push_back(std::move(t));
    if (comma == std::string_view::npos) break;
  }
  if (auto st = check_config(config); !st.ok()) return st.error();
  return config;
}

Result<AuthConfig> generate_tokens() {
  AuthConfig config;
  config.source = "generated";
  for (const Role role : kRoles) {
    std::array<unsigned char, 32> bytes{};
    if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1) {
      return Error{"cannot generate tokens: OpenSSL RAND_bytes failed (no entropy source?)"};
    }
    config.tokens.push_back(
        {std::string(to_string(role)), role, hex(bytes.data(), bytes.size()), ""});
  }
  return config;
}

std::string token_file_text(const AuthConfig& config) {
  std::string text =
      "# fleetpick API tokens. Keep this file private (mode 0600): anyone who reads it\n"
      "# can call the API. Send one as: Authorization: Bearer <token>\n"
      "tokens:\n";
  for (const TokenEntry& t : config.tokens) {
    text += fmt::format("  - name: {}\n    role: {}\n    token: \"{}\"\n", t.name,
                        to_string(t.role), t.token);
    if (!t.picker.empty()) text += fmt::format("    picker: {}\n", t.picker);
  }
  return text;
}

Status write_token_file(const std::string& path, const AuthConfig& config) {
  const std::filesystem::path target(path);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : ".";
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Error{fmt::format("{}: cannot create the folder: {}", dir.string(), ec.message())};
  ::chmod(dir.c_str(), 0700);  // best effort: a shared parent may not be ours to change
  const std::string temp =
      (dir / fmt::format(".{}.tmp.{}", target.filename().string(), ::getpid())).string();
  // 0600 from the start: a wider mode narrowed later would leave a window in
  // which others could open the file. fchmod undoes an unusual umask.
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return Error{fmt::format("{}: cannot create: {}", temp, errno_text(errno))};
  const std::string text = token_file_text(config);
  bool ok = ::fchmod(fd, 0600) == 0;
  for (size_t done = 0; ok && done < text.size();) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) done += static_cast<size_t>(n);
  }
  const int err = ok ? (::fsync(fd) == 0 ? 0 : errno) : errno;
  ::close(fd);
  if (!ok || err != 0) {
    ::unlink(temp.c_str());
    return Error{fmt::format("{}: cannot write the token file: {}", path, errno_text(err))};
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int rename_err = errno;
    ::unlink(temp.c_str());
    return Error{fmt::format("{}: cannot write the token file: {}", path, errno_text(rename_err))};
  }
  return sync_folder(dir.string());
}

Result<AuthConfig> load_auth(const AuthSources& sources, std::ostream& notice) {
  const auto warn_if_readable = [&](const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && (st.st_mode & 077) != 0) {
      notice << fmt::format(
          "fleetpick: warning: the token file {} is readable by others (mode {:04o}); "
          "chmod 600 it\n",
          path, st.st_mode & 0777);
    }
  };
  if (sources.file) {
    auto config = load_token_file(*sources.file);
    if (config.ok()) warn_if_readable(*sources.file);
    return config;
  }
  if (sources.env) return parse_tokens_env(*sources.env);
  const std::string path = (std::filesystem::path(sources.state_dir) / "tokens.yaml").string();
  if (std::filesystem::exists(path)) {
    auto config = load_token_file(path);
    if (config.ok()) warn_if_readable(path);
    return config;
  }
  auto config = generate_tokens();
  if (!config.ok()) return config;
  if (auto st = write_token_file(path, *config); !st.ok()) return st.error();
  config->source = path;
  notice << fmt::format(
      "fleetpick: no API tokens configured (--tokens FILE or FLEETPICK_TOKENS); generated one "
      "per role (wms, picker, viewer, admin) in {} (mode 0600)\n",
      path);
  return config;
}

Status check_picker_bindings(const AuthConfig& config, const std::vector<PickerView>& pickers) {
  for (size_t i = 0; i < config.tokens.size(); ++i) {
    const TokenEntry& t = config.tokens[i];
    if (t.picker.empty()) continue;
    const bool found = std::any_of(pickers.begin(), pickers.end(),
                                   [&](const PickerView& p) { return p.label == t.picker; });
    if (found) continue;
    const std::string labels =
        pickers.empty() ? std::string("none")
        : pickers.size() == 1
            ? pickers.front().label
            : fmt::format("{} to {}", pickers.front().label, pickers.back().label);
    return Error{fmt::format(
        "{}: token {} ('{}'): bound to picker '{}', which the site does not have; expected one "
        "of its pickers ({})",
        config.source, i + 1, t.name, t.picker, labels)};
  }
  return {};
}

Authenticator::Authenticator(const AuthConfig& config, Equal equal) : equal_(std::move(equal)) {
  for (const TokenEntry& t : config.tokens) {
    entries_.push_back({sha256_hex(t.token), Caller{t.role, t.name, t.picker}});
  }
}

Authenticator::Outcome Authenticator::authenticate(
    const std::optional<std::string>& authorization) const {
  Outcome outcome;
  if (!authorization) {
    outcome.failure = Failure::kMissing;
    return outcome;
  }
  const std::string_view header = *authorization;
  const size_t space = header.find(' ');
  if (space == std::string_view::npos || !iequals(header.substr(0, space), "Bearer")) {
    outcome.failure = Failure::kMalformed;
    return outcome;
  }
  std::string_view token = header.substr(space + 1);
  while (!token.empty() && token.front() == ' ') token.remove_prefix(1);
  while (!token.empty() && token.back() == ' ') token.remove_suffix(1);
  if (token.empty()) {
    outcome.failure = Failure::kMalformed;
    return outcome;
  }
  const std::string digest = sha256_hex(token);
  outcome.fingerprint = digest.substr(0, 12);
  // Every entry is compared, whatever matched before.
  const Entry* found = nullptr;
  for (const Entry& entry : entries_) {
    if (equal_(digest, entry.digest)) found = &entry;
  }
  if (found == nullptr) {
    outcome.failure = Failure::kUnknownToken;
    return outcome;
  }
  outcome.caller = found->caller;
  return outcome;
}

}  // namespace fleetpick::server
