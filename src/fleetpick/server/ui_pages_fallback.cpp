// The pages embedded when the build has no web bundle (FLEETPICK_BUILD_WEB=OFF):
// they say so, so that / and /picker still answer and point to the API.
#include "fleetpick/server/ui_pages.h"

namespace fleetpick::server::ui_internal {

namespace {

constexpr std::string_view kPage = R"html(<!doctype html>
<html lang="en">
<head><meta charset="utf-8"><title>fleetpick</title></head>
<body>
<main>
<h1>fleetpick</h1>
<p>This fleetpick binary was built without the web bundle (FLEETPICK_BUILD_WEB=OFF),
so it has no dashboard or picker screen. The HTTP API is served as usual:
see <a href="/v1/openapi.yaml">/v1/openapi.yaml</a>.</p>
</main>
</body>
</html>
)html";

}  // namespace

std::optional<UiPage> ui_page(std::string_view name) {
  if (name != "dashboard" && name != "picker") return std::nullopt;
  return UiPage{kPage, "\"fallback-1\"",
                "default-src 'none'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"};
}

bool ui_pages_bundled() { return false; }

}  // namespace fleetpick::server::ui_internal
