// Fuzz target: the layout CSV tables (tables.h), in memory. The input holds
// up to four tables separated by lines "==": fiducials.csv, bins.csv,
// stations.csv, slotting.csv. Each later table is read against the earlier
// ones; where fiducials or bins are missing or rejected, small valid tables
// stand in, so every reader sees fuzzed text. Tables that are accepted are
// written out and read back, and must give the same model (tables.h promises
// an exact round trip).
#include <string>
#include <string_view>
#include <vector>

#include "fleetpick/core/csv.h"
#include "fleetpick/warehouse/tables.h"
#include "fuzz_util.h"

namespace {

using namespace fleetpick;

constexpr std::string_view kFiducials = "fiducial_id,x,y,yaw\n1,0,0,0\n2,1,0,1.5\n1001,2,3,0\n";
constexpr std::string_view kBins = "bin,fiducial_id\nL01001A,1001\nL01001B,1001\n";

std::vector<std::string_view> split_tables(std::string_view text) {
  std::vector<std::string_view> parts;
  for (;;) {
    const size_t at = text.find("\n==\n");
    if (at == std::string_view::npos) break;
    parts.push_back(text.substr(0, at + 1));
    text = text.substr(at + 4);
  }
  parts.push_back(text);
  return parts;
}

template <typename T, typename Read>
Result<T> read_table(std::string_view text, const char* name, Read read) {
  auto csv = parse_csv(text, name);
  if (!csv.ok()) return csv.error();
  return read(*csv);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<std::string_view> parts = split_tables(fuzz::as_text(data, size));
  const auto part = [&](size_t i) { return i < parts.size() ? parts[i] : std::string_view(); };

  const auto read_fiducials = [](const CsvTable& t) { return fiducials_from_csv(t); };
  auto fiducials = read_table<FiducialTable>(part(0), "fiducials.csv", read_fiducials);
  if (fiducials.ok()) {
    auto back = read_table<FiducialTable>(fiducials_to_csv(*fiducials), "back.csv", read_fiducials);
    fuzz::check(back.ok() && *back == *fiducials, "fiducials.csv does not round-trip");
  } else {
    fiducials = read_table<FiducialTable>(kFiducials, "base.csv", read_fiducials);
    if (!fiducials.ok()) fuzz::harness_failure(fiducials.error().message);
  }

  const auto read_bins = [&](const CsvTable& t) {
    return bins_from_csv(t, *fiducials, "fiducials.csv");
  };
  auto bins = read_table<BinTable>(part(1), "bins.csv", read_bins);
  if (bins.ok()) {
    auto back = read_table<BinTable>(bins_to_csv(*bins), "back.csv", read_bins);
    fuzz::check(back.ok() && *back == *bins, "bins.csv does not round-trip");
  } else {
    // The stand-in bins name the stand-in fiducials, so both are replaced.
    fiducials = read_table<FiducialTable>(kFiducials, "base.csv", read_fiducials);
    if (!fiducials.ok()) fuzz::harness_failure(fiducials.error().message);
    bins = read_table<BinTable>(kBins, "base.csv", read_bins);
    if (!bins.ok()) fuzz::harness_failure(bins.error().message);
  }

  const auto read_stations = [&](const CsvTable& t) {
    return stations_from_csv(t, *fiducials, "fiducials.csv");
  };
  if (auto stations = read_table<std::vector<Station>>(part(2), "stations.csv", read_stations);
      stations.ok()) {
    auto back =
        read_table<std::vector<Station>>(stations_to_csv(*stations), "back.csv", read_stations);
    fuzz::check(back.ok() && *back == *stations, "stations.csv does not round-trip");
  }

  const auto read_slotting = [&](const CsvTable& t) {
    return slotting_from_csv(t, *bins, "bins.csv");
  };
  if (auto slotting = read_table<Slotting>(part(3), "slotting.csv", read_slotting); slotting.ok()) {
    auto back = read_table<Slotting>(slotting_to_csv(*slotting), "back.csv", read_slotting);
    fuzz::check(back.ok() && *back == *slotting, "slotting.csv does not round-trip");
  }
  return 0;
}
