// Fuzz target: a scenario YAML document applied on top of the default
// scenario (what `fleetpick simulate --scenario x.yaml` reads). Any input
// must give a scenario or an error, never a crash, a hang or a sanitizer
// report. A scenario that is accepted and validates must also survive
// scenario_to_yaml and read back, since --print-scenario promises a loadable
// file.
#include <string>

#include "fleetpick/sim/scenario.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  static const sim::Scenario base = sim::default_scenario();
  const std::string text(fuzz::as_text(data, size));
  auto scenario = sim::apply_scenario_yaml(base, text, "fuzz.yaml");
  if (!scenario.ok()) return 0;
  if (!sim::validate_scenario(*scenario).ok()) return 0;
  const std::string printed = sim::scenario_to_yaml(*scenario);
  auto again = sim::apply_scenario_yaml(base, printed, "printed.yaml");
  fuzz::check(again.ok(), "scenario_to_yaml output does not read back: " +
                              (again.ok() ? std::string() : again.error().message) + "\n" +
                              printed);
  return 0;
}
