// The page embedded when the build has no web bundle (FLEETPICK_BUILD_WEB=OFF):
// it shows the report data as text, so reports still open and carry their data.
#include "fleetpick/report/html_bundle.h"

namespace fleetpick::report_internal {

std::string_view page_template() {
  return R"html(<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@@FLEETPICK_TITLE@@</title>
</head>
<body>
<p><b>This fleetpick binary was built without the web bundle</b> (FLEETPICK_BUILD_WEB=OFF),
so this report has no charts. The report data follows.</p>
<pre id="raw"></pre>
<script type="application/json" id="report-data">@@FLEETPICK_REPORT_DATA@@</script>
<script>
document.getElementById('raw').textContent =
    JSON.stringify(JSON.parse(document.getElementById('report-data').textContent), null, 2);
window.__reportReady = true;
</script>
</body>
</html>
)html";
}

bool page_has_bundle() { return false; }

}  // namespace fleetpick::report_internal
