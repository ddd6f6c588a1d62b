// Fuzz target: report data JSON as `fleetpick report --data` reads it
// (html_report.h load_report_data), then rendered into the page. The loader
// takes a path, so each input is handed over as an in-memory file
// (fuzz_util.h). No exception may escape and no input may exhaust the
// stack.
#include "fleetpick/report/html_report.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  static const fuzz::MemFile file("report.json");
  const std::string& path = file.write(fuzz::as_text(data, size));
  auto report = load_report_data(path);
  if (!report.ok()) return 0;
  const std::string page = render_html_report(*report);
  fuzz::check(!page.empty(), "empty page for accepted report data");
  return 0;
}
