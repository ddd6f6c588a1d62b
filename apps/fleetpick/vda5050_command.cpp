// `fleetpick vda5050 broker-config`: writes a mosquitto configuration for a
// VDA 5050 site (src/fleetpick/vda5050/broker_config.h): mosquitto.conf,
// password_file, acl_file, and credentials.json with every vehicle's and the
// master's MQTT password. The secrets (password_file, credentials.json) are
// created 0600; run mosquitto as the user that owns them.
#include <fcntl.h>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>

#include "commands.h"
#include "fleetpick/vda5050/broker_config.h"

namespace fleetpick::cli {
namespace {

struct BrokerConfigOptions {
  int robots = 0;
  std::string manufacturer = "fleetpick";
  std::string serial_prefix = "amr";
  std::string out;
  std::string bind = "0.0.0.0";
  int port = 1883;
  std::string user;  // default: the user running broker-config
};
BrokerConfigOptions& broker_config_options() {
  static BrokerConfigOptions options;
  return options;
}

// Written under a temporary name with `mode` from the start (a secret is
// never readable by others, not even briefly), fsync'd, renamed.
Status write_file_mode(const std::filesystem::path& path, const std::string& content, mode_t mode) {
  const std::string tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) return Error{path.string() + ": cannot create: " + std::strerror(errno)};
  ::fchmod(fd, mode);  // O_CREAT's mode is masked by the umask; an old file keeps its own
  size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      return Error{path.string() + ": write failed: " + why};
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0 || ::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Error{path.string() + ": " + why};
  }
  return Status::Ok();
}

int run_broker_config(const BrokerConfigOptions& o) {
  auto site = vda5050::make_site(o.robots, o.manufacturer, o.serial_prefix);
  if (!site) {
    std::cerr << "fleetpick vda5050 broker-config: " << site.error().message << "\n";
    return 2;
  }
  if (o.port < 1 || o.port > 65535) {
    std::cerr << "fleetpick vda5050 broker-config: --port " << o.port << ": expected 1..65535\n";
    return 2;
  }
  site->port = o.port;
  site->bind_address = o.bind;
  // mosquitto started as root switches to `user` before reading
  // password_file: by default the user writing the files, so it can read
  // them. With --user and as root, the secrets are handed to that user.
  const passwd* me = ::getpwuid(::geteuid());
  site->run_as_user = !o.user.empty() ? o.user : (me != nullptr ? me->pw_name : "");
  uid_t owner_uid = static_cast<uid_t>(-1);
  gid_t owner_gid = static_cast<gid_t>(-1);
  if (!o.user.empty()) {
    const passwd* pw = ::getpwnam(o.user.c_str());
    if (pw == nullptr) {
      std::cerr << "fleetpick vda5050 broker-config: --user " << o.user << ": no such user\n";
      return 2;
    }
    owner_uid = pw->pw_uid;
    owner_gid = pw->pw_gid;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  const std::filesystem::path dir = std::filesystem::absolute(o.out, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    std::cerr << "fleetpick vda5050 broker-config: --out " << o.out
              << ": cannot create the folder\n";
    return 1;
  }
  auto passwords = vda5050::password_file(*site);
  if (!passwords) {
    std::cerr << "fleetpick vda5050 broker-config: " << passwords.error().message << "\n";
    return 1;
  }
  const struct {
    const char* name;
    std::string content;
    mode_t mode;
  } files[] = {
      {"mosquitto.conf", vda5050::mosquitto_conf(*site, dir.string()), 0644},
      {"acl_file", vda5050::acl_file(*site), 0644},
      {"password_file", *passwords, 0600},
      {"credentials.json", vda5050::credentials_json(*site), 0600},
  };
  for (const auto& f : files) {
    if (const Status st = write_file_mode(dir / f.name, f.content, f.mode); !st) {
      std::cerr << "fleetpick vda5050 broker-config: " << st.error().message << "\n";
      return 1;
    }
    const bool broker_reads = std::string(f.name) != "credentials.json";
    if (broker_reads && owner_uid != static_cast<uid_t>(-1) && owner_uid != ::geteuid() &&
        ::chown((dir / f.name).c_str(), owner_uid, owner_gid) != 0) {
      std::cerr << "fleetpick vda5050 broker-config: " << (dir / f.name).string()
                << ": cannot hand it to user " << o.user << ": " << std::strerror(errno) << "\n";
      return 1;
    }
  }
  std::cout << "wrote " << (dir / "mosquitto.conf").string() << ", acl_file, password_file and "
            << "credentials.json (" << site->vehicles.size() << " vehicles "
            << site->vehicles.front().serial_number << ".." << site->vehicles.back().serial_number
            << ", master user " << site->master.username << ")\n"
            << "run: mosquitto -c " << (dir / "mosquitto.conf").string() << "\n";
  return 0;
}

}  // namespace

void add_vda5050_command(CLI::App& app, ExitCode& exit_code) {
  auto* group = app.add_subcommand("vda5050", "VDA 5050 tools (docs/vda5050.md)");
  group->require_subcommand(1);
  auto* cmd = group->add_subcommand(
      "broker-config",
      "Write mosquitto.conf, password_file, acl_file and credentials.json for a VDA 5050 site");
  BrokerConfigOptions& o = broker_config_options();
  cmd->add_option("--robots", o.robots, "Number of vehicles (serials PREFIX-001..)")->required();
  cmd->add_option("--manufacturer", o.manufacturer, "The manufacturer topic level")
      ->capture_default_str();
  cmd->add_option("--serial-prefix", o.serial_prefix, "Serial numbers are PREFIX-NNN")
      ->capture_default_str();
  cmd->add_option("--out", o.out, "Folder to write into (created)")->required();
  cmd->add_option("--bind", o.bind, "Listener address")->capture_default_str();
  cmd->add_option("--port", o.port, "Listener port")->capture_default_str();
  cmd->add_option("--user", o.user,
                  "The user mosquitto runs as when started by root (default: you); as root, "
                  "password_file and acl_file are handed to it");
  cmd->callback([&o, &exit_code] { exit_code.value = run_broker_config(o); });
}

}  // namespace fleetpick::cli
