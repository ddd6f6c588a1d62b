// Internal to fleetpick_server: the browser screens of `fleetpick serve`
// (docs/ui.md), the dashboard at / and the picker UI at /picker, embedded at
// build time. With FLEETPICK_BUILD_WEB=ON each is a self-contained page built
// from web/src/live/ (web/build-ui.mjs: script and CSS inlined, no other
// request but the API) and embedded by web/scripts/embed-ui-cpp.mjs; with OFF,
// ui_pages_fallback.cpp's pages, which say the binary has no UI.
//
// Each page comes with its ETag (a hash of the bytes, quoted) and the
// Content-Security-Policy it needs: the inline script is allowed by its
// SHA-256, nothing else runs, and the page may only connect to its origin.
// Thread safety: returns views of static, immutable data.
#pragma once

#include <optional>
#include <string_view>

namespace fleetpick::server::ui_internal {

struct UiPage {
  std::string_view html;
  std::string_view etag;  // with its quotes: "\"1a2b...\""
  std::string_view content_security_policy;
};

// "dashboard" or "picker"; nullopt for any other name.
std::optional<UiPage> ui_page(std::string_view name);
// False for the fallback pages.
bool ui_pages_bundled();

}  // namespace fleetpick::server::ui_internal
