// Internal to fleetpick_report: the report page template, embedded at build
// time. With FLEETPICK_BUILD_WEB=ON it is web/'s built page (ECharts bundle and
// CSS inlined; a .cpp generated under the build dir by web/scripts/embed-cpp.mjs);
// with OFF, html_bundle_fallback.cpp's minimal page. Either holds the markers
// @@FLEETPICK_TITLE@@ and @@FLEETPICK_REPORT_DATA@@ exactly once.
// Thread safety: both functions return views of static, immutable data.
#pragma once

#include <string_view>

namespace fleetpick::report_internal {

std::string_view page_template();
// False for the fallback page (no charts), true for the real bundle.
bool page_has_bundle();

}  // namespace fleetpick::report_internal
