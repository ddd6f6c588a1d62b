// The OpenAPI 3.1 document of the HTTP API (docs/api/openapi.yaml), embedded
// into the binary at build time (cmake/embed_text.cmake) so that
// GET /v1/openapi.yaml serves it without the source tree.
// Thread safety: returns a view of static, immutable data.
#pragma once

#include <string_view>

namespace fleetpick::server {

std::string_view openapi_document();

}  // namespace fleetpick::server
