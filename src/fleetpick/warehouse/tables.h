// CSV import and export of the warehouse tables (docs/layout.md):
//   fiducials.csv  fiducial_id,x,y,z,qx,qy,qz,qw   (FIG. 6; z optional; the
//                  quaternion may be replaced by a `yaw` column in radians)
//   bins.csv       bin,fiducial_id                 (FIG. 7)
//   stations.csv   name,kind,fiducial_id           (kind: induction|packing|charging)
//   slotting.csv   sku,bin,quantity,popularity,description
//                  (popularity optional, default 1; description optional:
//                  the item as the picker's screen names it, per SKU)
// Every table has a header row; column order is free. Errors read
// "file:line: what is wrong" and name the key (fiducial id, bin, SKU, station).
// Numbers are written in the shortest form that reads back to the same double,
// so export followed by import reproduces the model exactly.
// Pure functions apart from the *_file helpers, which only read or write.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fleetpick/core/csv.h"
#include "fleetpick/core/result.h"
#include "fleetpick/warehouse/model.h"

namespace fleetpick {

std::string fiducials_to_csv(const FiducialTable& table);
std::string bins_to_csv(const BinTable& table);
std::string stations_to_csv(const std::vector<Station>& stations);
std::string slotting_to_csv(const Slotting& slotting);

// Duplicate ids, non-positive ids and non-unit quaternions are errors.
Result<FiducialTable> fiducials_from_csv(const CsvTable& csv);
// Bad codes, duplicate bins and bins whose fiducial is not in `fiducials` are
// errors; `fiducials_source` names that table in the message.
Result<BinTable> bins_from_csv(const CsvTable& csv, const FiducialTable& fiducials,
                               std::string_view fiducials_source);
Result<std::vector<Station>> stations_from_csv(const CsvTable& csv, const FiducialTable& fiducials,
                                               std::string_view fiducials_source);
// Every bin must be in `bins`; a SKU listed twice must repeat its popularity,
// and the description if both rows give one.
Result<Slotting> slotting_from_csv(const CsvTable& csv, const BinTable& bins,
                                   std::string_view bins_source);

// The table files of one warehouse. Unset paths leave that table untouched.
struct TableFiles {
  std::optional<std::string> fiducials;
  std::optional<std::string> bins;
  std::optional<std::string> stations;
  std::optional<std::string> slotting;
};

// Reads the given tables into `warehouse`, in dependency order (fiducials,
// bins, stations, slotting). On error `warehouse` is unchanged.
Status import_tables(Warehouse& warehouse, const TableFiles& files);

// Writes fiducials.csv, bins.csv, stations.csv and slotting.csv into dir
// (created if missing).
Status export_tables(const Warehouse& warehouse, const std::string& dir);

}  // namespace fleetpick
