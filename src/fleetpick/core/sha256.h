// SHA-256 digests (through OpenSSL's libcrypto EVP interface) for the run
// manifests: a file's identity that survives copying, unlike its mtime.
#pragma once

#include <memory>
#include <string>
#include <string_view>

namespace fleetpick {

// The digest of `data` as 64 lowercase hex digits.
std::string sha256_hex(std::string_view data);

// The same digest of data fed in pieces (a file streamed as it is written):
// update() in order, then hex() once.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(Sha256&&) noexcept;
  Sha256& operator=(Sha256&&) noexcept;
  void update(std::string_view data);
  // REQUIRES: called once; later update() or hex() calls are errors.
  std::string hex();

 private:
  struct Context;
  std::unique_ptr<Context> ctx_;
};

}  // namespace fleetpick
