// SHA-256 digests (through OpenSSL's libcrypto EVP interface) for the run
// manifests: a file's identity that survives copying, unlike its mtime.
#pragma once

#include <string>
#include <string_view>

namespace fleetpick {

// The digest of `data` as 64 lowercase hex digits.
std::string sha256_hex(std::string_view data);

}  // namespace fleetpick
