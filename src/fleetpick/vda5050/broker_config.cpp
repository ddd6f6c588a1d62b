#include "fleetpick/vda5050/broker_config.h"

#include <fmt/format.h>
#include <openssl/evp.h>
#include <openssl/rand.h>

#include <nlohmann/json.hpp>

#include "fleetpick/vda5050/topics.h"

namespace fleetpick::vda5050 {

namespace {

std::string base64(const unsigned char* data, size_t n) {
  std::string out(4 * ((n + 2) / 3) + 1, '\0');
  const int len =
      EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()), data, static_cast<int>(n));
  out.resize(static_cast<size_t>(len));
  return out;
}

std::string prefix_of(const BrokerSite& s) {
  return fmt::format("{}/{}/{}", s.interface_name, s.major_version, s.manufacturer);
}

}  // namespace

Result<std::string> random_secret(int bytes) {
  std::string raw(static_cast<size_t>(bytes), '\0');
  if (RAND_bytes(reinterpret_cast<unsigned char*>(raw.data()), bytes) != 1)
    return Error{"random_secret: OpenSSL RAND_bytes failed"};
  std::string b = base64(reinterpret_cast<const unsigned char*>(raw.data()), raw.size());
  std::string out;
  for (char c : b) {
    if (c == '+')
      out += '-';
    else if (c == '/')
      out += '_';
    else if (c != '=')
      out += c;
  }
  return out;
}

Result<BrokerSite> make_site(int vehicles, const std::string& manufacturer,
                             const std::string& serial_prefix) {
  if (vehicles < 1 || vehicles > 100'000)
    return Error{fmt::format("--robots {}: expected 1..100000", vehicles)};
  if (auto st = check_topic_level("--manufacturer", manufacturer); !st) return st.error();
  if (auto st = check_topic_level("--serial-prefix", serial_prefix); !st) return st.error();
  BrokerSite site;
  site.manufacturer = manufacturer;
  auto secret = random_secret(18);
  if (!secret) return secret.error();
  site.master = {"fleetpick-master", *secret, ""};
  const int width = vehicles >= 1000 ? static_cast<int>(std::to_string(vehicles).size()) : 3;
  for (int i = 1; i <= vehicles; ++i) {
    auto pw = random_secret(18);
    if (!pw) return pw.error();
    const std::string serial = fmt::format("{}-{:0{}}", serial_prefix, i, width);
    site.vehicles.push_back({serial, *pw, serial});
  }
  return site;
}

std::string mosquitto_conf(const BrokerSite& site, const std::string& dir) {
  return fmt::format(
      "# mosquitto configuration for a fleetpick VDA 5050 site ({} vehicles of {}),\n"
      "# written by `fleetpick vda5050 broker-config`. See docs/vda5050.md.\n"
      "{}"
      "per_listener_settings false\n"
      "listener {} {}\n"
      "allow_anonymous false\n"
      "password_file {}/password_file\n"
      "acl_file {}/acl_file\n"
      "# VDA 5050 needs no persistence: vehicles republish their retained\n"
      "# connection and factsheet on every (re)connect.\n"
      "persistence false\n"
      "max_queued_messages 1000\n"
      "log_dest stderr\n"
      "log_type error\nlog_type warning\nlog_type notice\nlog_type information\n"
      "#\n"
      "# TLS (recommended for real robots): a second listener with a\n"
      "# certificate; clients then connect to 8883 with the CA file.\n"
      "# listener 8883\n"
      "# cafile /etc/mosquitto/ca_certificates/ca.crt\n"
      "# certfile /etc/mosquitto/certs/server.crt\n"
      "# keyfile /etc/mosquitto/certs/server.key\n"
      "# tls_version tlsv1.2\n",
      site.vehicles.size(), site.manufacturer,
      site.run_as_user.empty() ? std::string()
                               : fmt::format("# Started as root, mosquitto switches to this user; "
                                             "it must own password_file.\nuser {}\n",
                                             site.run_as_user),
      site.port, site.bind_address, dir, dir);
}

std::string acl_file(const BrokerSite& site) {
  const std::string p = prefix_of(site);
  std::string out = fmt::format(
      "# mosquitto ACL for a fleetpick VDA 5050 site, written by\n"
      "# `fleetpick vda5050 broker-config`: each vehicle publishes only on its\n"
      "# own topics; the master reads all vehicles and commands them.\n\n"
      "user {}\n",
      site.master.username);
  for (const char* t : {"state", "connection", "visualization", "factsheet"})
    out += fmt::format("topic read {}/+/{}\n", p, t);
  for (const char* t : {"order", "instantActions"})
    out += fmt::format("topic write {}/+/{}\n", p, t);
  for (const auto& v : site.vehicles) {
    out += fmt::format("\nuser {}\n", v.username);
    for (const char* t : {"state", "connection", "visualization", "factsheet"})
      out += fmt::format("topic write {}/{}/{}\n", p, v.serial_number, t);
    for (const char* t : {"order", "instantActions"})
      out += fmt::format("topic read {}/{}/{}\n", p, v.serial_number, t);
  }
  return out;
}

std::string mosquitto_password_hash(const std::string& password, const std::string& salt) {
  constexpr int kIterations = 101;
  unsigned char hash[64];
  PKCS5_PBKDF2_HMAC(password.data(), static_cast<int>(password.size()),
                    reinterpret_cast<const unsigned char*>(salt.data()),
                    static_cast<int>(salt.size()), kIterations, EVP_sha512(), sizeof(hash), hash);
  return fmt::format("$7${}${}${}", kIterations,
                     base64(reinterpret_cast<const unsigned char*>(salt.data()), salt.size()),
                     base64(hash, sizeof(hash)));
}

Result<std::string> password_file(const BrokerSite& site) {
  std::string out;
  std::vector<const Credential*> all = {&site.master};
  for (const auto& v : site.vehicles) all.push_back(&v);
  for (const Credential* c : all) {
    std::string salt(12, '\0');
    if (RAND_bytes(reinterpret_cast<unsigned char*>(salt.data()), 12) != 1)
      return Error{"password_file: OpenSSL RAND_bytes failed"};
    out += c->username + ":" + mosquitto_password_hash(c->password, salt) + "\n";
  }
  return out;
}

std::string credentials_json(const BrokerSite& site) {
  nlohmann::json vehicles = nlohmann::json::array();
  for (const auto& v : site.vehicles)
    vehicles.push_back(
        {{"serialNumber", v.serial_number}, {"username", v.username}, {"password", v.password}});
  nlohmann::json j = {
      {"interfaceName", site.interface_name},
      {"majorVersion", site.major_version},
      {"manufacturer", site.manufacturer},
      {"port", site.port},
      {"master", {{"username", site.master.username}, {"password", site.master.password}}},
      {"vehicles", std::move(vehicles)}};
  return j.dump(2) + "\n";
}

Result<BrokerSite> parse_credentials_json(const std::string& text, const std::string& source) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return Error{fmt::format("{}: not a JSON object", source)};
  const auto str = [&](const nlohmann::json& o, const char* key,
                       const std::string& where) -> Result<std::string> {
    if (!o.is_object() || !o.contains(key) || !o[key].is_string())
      return Error{fmt::format("{}: {}{}: expected a string", source, where, key)};
    return o[key].get<std::string>();
  };
  BrokerSite s;
  auto m = str(j, "manufacturer", "");
  if (!m) return m.error();
  s.manufacturer = *m;
  if (j.contains("interfaceName") && j["interfaceName"].is_string())
    s.interface_name = j["interfaceName"].get<std::string>();
  if (j.contains("majorVersion") && j["majorVersion"].is_string())
    s.major_version = j["majorVersion"].get<std::string>();
  if (j.contains("port") && j["port"].is_number_integer()) s.port = j["port"].get<int>();
  if (!j.contains("master")) return Error{fmt::format("{}: master: expected an object", source)};
  auto mu = str(j["master"], "username", "master.");
  if (!mu) return mu.error();
  auto mp = str(j["master"], "password", "master.");
  if (!mp) return mp.error();
  s.master = {*mu, *mp, ""};
  if (!j.contains("vehicles") || !j["vehicles"].is_array())
    return Error{fmt::format("{}: vehicles: expected an array", source)};
  for (size_t i = 0; i < j["vehicles"].size(); ++i) {
    const auto& v = j["vehicles"][i];
    const std::string where = fmt::format("vehicles[{}].", i);
    auto serial = str(v, "serialNumber", where);
    if (!serial) return serial.error();
    auto user = str(v, "username", where);
    if (!user) return user.error();
    auto pw = str(v, "password", where);
    if (!pw) return pw.error();
    s.vehicles.push_back({*user, *pw, *serial});
  }
  return s;
}

}  // namespace fleetpick::vda5050
