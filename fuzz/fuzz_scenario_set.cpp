// Fuzz target: `--set key=value` overrides. Each line of the input is one
// assignment, applied in order on the default scenario as `fleetpick
// simulate --set ... --set ...` does, then the cross-key checks. A line
// "grid SPEC" is a `fleetpick sweep --grid SPEC` instead (ranges included).
// Any input must give a scenario or an error, never a crash or a sanitizer
// report.
#include <string>
#include <string_view>

#include "fleetpick/sim/scenario.h"
#include "fleetpick/sim/sweep.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  static const sim::Scenario base = sim::default_scenario();
  std::string_view rest = fuzz::as_text(data, size);
  sim::Scenario scenario = base;
  while (!rest.empty()) {
    const size_t eol = rest.find('\n');
    const std::string line(rest.substr(0, eol));
    rest = eol == std::string_view::npos ? std::string_view() : rest.substr(eol + 1);
    if (line.starts_with("grid ")) {
      auto axis = sim::parse_grid(line.substr(5));
      if (axis.ok())
        fuzz::check(!axis->values.empty(), "parse_grid: accepted an axis without values");
      continue;
    }
    auto next = sim::apply_override(scenario, line);
    if (!next.ok()) return 0;
    scenario = std::move(*next);
  }
  (void)sim::validate_scenario(scenario);
  return 0;
}
