// Fuzz target: a WMS orders CSV (stream.h read_orders_csv) against the
// default warehouse, whose SKUs are SKU000001... The reader takes a path, so
// each input is handed over as an in-memory file (fuzz_util.h).
// Accepted orders must respect the documented column ranges.
#include "fleetpick/orders/stream.h"
#include "fleetpick/warehouse/generator.h"
#include "fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fleetpick;
  static const fuzz::MemFile file("orders.csv");
  static const Warehouse warehouse = [] {
    auto w = default_warehouse();
    if (!w.ok()) fuzz::harness_failure(w.error().message);
    return std::move(*w);
  }();
  const std::string& path = file.write(fuzz::as_text(data, size));
  auto orders = read_orders_csv(path, warehouse);
  if (!orders.ok()) return 0;
  for (const Order& o : *orders) {
    fuzz::check(o.release.count() >= 0, "negative release time accepted");
    for (const OrderLine& line : o.lines)
      fuzz::check(line.quantity >= 1 && line.quantity <= kMaxLineQuantity,
                  "line quantity out of range accepted");
  }
  return 0;
}
