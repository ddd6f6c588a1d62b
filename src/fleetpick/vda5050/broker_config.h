// The mosquitto configuration of a VDA 5050 site, as written by
// `fleetpick vda5050 broker-config` (docs/vda5050.md, "Connecting a real
// robot"): one MQTT user per vehicle and one for the master control, and an
// ACL under which
//   - a vehicle publishes only on its own uagv/v2/M/<serial>/{state,
//     connection, visualization, factsheet} and reads only its own
//     order and instantActions;
//   - the master reads every vehicle's state, connection, visualization and
//     factsheet and writes every vehicle's order and instantActions.
// mosquitto drops a publish the ACL denies (the publisher is not told), so
// a vehicle cannot pose as another.
//
// Passwords are stored in mosquitto 2.0's own format, "$7$" = PBKDF2 with
// HMAC-SHA512, 101 iterations, a 12-byte salt, base64 (what
// `mosquitto_passwd` writes), computed here with OpenSSL's
// PKCS5_PBKDF2_HMAC so no mosquitto tool is needed.
//
// Pure functions except random_secret(), which reads OpenSSL's CSPRNG.
#pragma once

#include <string>
#include <vector>

#include "fleetpick/core/result.h"

namespace fleetpick::vda5050 {

struct Credential {
  std::string username;
  std::string password;
  std::string serial_number;  // "" for the master
};

struct BrokerSite {
  std::string manufacturer;
  std::string interface_name = "uagv";
  std::string major_version = "v2";
  std::string bind_address = "0.0.0.0";
  int port = 1883;
  // mosquitto's `user`: started as root, it switches to this user, which
  // must be able to read password_file (0600). "root" keeps root.
  std::string run_as_user;
  Credential master;
  std::vector<Credential> vehicles;
};

// n vehicles "<prefix>-001".. with random passwords, and the master.
Result<BrokerSite> make_site(int vehicles, const std::string& manufacturer,
                             const std::string& serial_prefix);

// `dir` is where password_file and acl_file are (absolute, mosquitto
// resolves relative paths against its working directory).
std::string mosquitto_conf(const BrokerSite& site, const std::string& dir);
std::string acl_file(const BrokerSite& site);
// One "user:$7$101$salt$hash" line per credential, salts drawn fresh.
Result<std::string> password_file(const BrokerSite& site);
// The $7$ hash of `password` with a given salt (for tests).
std::string mosquitto_password_hash(const std::string& password, const std::string& salt);
// The credentials as JSON for agv-sim and the master (written 0600).
std::string credentials_json(const BrokerSite& site);
Result<BrokerSite> parse_credentials_json(const std::string& text, const std::string& source);

// `bytes` random bytes, as URL-safe base64 without padding.
Result<std::string> random_secret(int bytes);

}  // namespace fleetpick::vda5050
