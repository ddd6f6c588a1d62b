// The warehouse model (patent FIG. 4-8): map geometry, fiducials with poses,
// bin locations mapped to fiducials, SKUs slotted into bins, and stations.
// All three layout sources (the parametric generator, a layout YAML file and a
// ROS map_server map with CSV tables) produce this same model.
//
// The lookup chain (FIG. 8) is SKU -> bin location -> fiducial id -> pose;
// each step fails with an error naming the missing key and the table.
//
// Thread safety: const methods may be called concurrently; mutation must be
// finished before a Warehouse is shared.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "fleetpick/core/ids.h"
#include "fleetpick/core/result.h"
#include "fleetpick/geometry/geometry.h"

namespace fleetpick {

// Bin location code: 'L' + 2-digit aisle + 3-digit bay + bin letter (A-Z),
// e.g. L01001A (FIG. 7).
struct BinCode {
  int aisle = 0;  // 1..99
  int bay = 0;    // 1..999
  char bin = 'A';
  std::string str() const;
  // The shelf location: the code without the bin letter (e.g. L01001).
  std::string shelf_location() const;
  friend bool operator==(const BinCode&, const BinCode&) = default;
};
// Rejects anything that is not exactly L\d\d\d\d\d[A-Z]; aisle and bay >= 1.
Result<BinCode> parse_bin_code(std::string_view text);

struct Fiducial {
  FiducialId id;
  Pose pose;
  friend bool operator==(const Fiducial&, const Fiducial&) = default;
};

// FIG. 6: fiducial id -> pose. Keeps insertion order; index_of() gives the
// dense index (0..size-1) used by routing.
class FiducialTable {
 public:
  // REQUIRES nothing; fails if the id is already present.
  Status add(Fiducial fiducial);
  Result<Pose> pose(FiducialId id) const;
  std::optional<size_t> index_of(FiducialId id) const;
  const std::vector<Fiducial>& all() const { return fiducials_; }
  size_t size() const { return fiducials_.size(); }
  // Same fiducials with the same poses, in the same order.
  friend bool operator==(const FiducialTable& a, const FiducialTable& b) {
    return a.fiducials_ == b.fiducials_;
  }

 private:
  std::vector<Fiducial> fiducials_;
  std::unordered_map<FiducialId, size_t> index_;
};

struct BinLocation {
  BinCode code;
  FiducialId fiducial;
  friend bool operator==(const BinLocation&, const BinLocation&) = default;
};

// FIG. 7: bin location -> fiducial id; many bins share one fiducial.
class BinTable {
 public:
  Status add(BinLocation bin);
  Result<FiducialId> fiducial_of(std::string_view bin_code) const;
  const BinLocation* find(std::string_view bin_code) const;
  const std::vector<BinLocation>& all() const { return bins_; }
  size_t size() const { return bins_.size(); }
  friend bool operator==(const BinTable& a, const BinTable& b) { return a.bins_ == b.bins_; }

 private:
  std::vector<BinLocation> bins_;
  std::unordered_map<std::string, size_t> index_;
};

struct SlotEntry {
  std::string sku;
  std::string bin;  // bin location code
  int64_t quantity = 0;
  friend bool operator==(const SlotEntry&, const SlotEntry&) = default;
};

// SKU -> the bin location(s) holding it, with quantities. Keeps insertion
// order; popularity (relative demand weight) is kept per SKU for order
// generation, and an item description (what the picker's screen shows;
// "" when the site has none).
class Slotting {
 public:
  // A SKU may be in several bins; the same (sku, bin) pair twice is an error.
  Status add(SlotEntry entry);
  Status set_popularity(std::string_view sku, double weight);
  // At most kMaxDescriptionBytes of UTF-8 without control characters.
  Status set_description(std::string_view sku, std::string description);
  static constexpr size_t kMaxDescriptionBytes = 256;
  // The bins of a SKU, in insertion order, or an error naming the SKU.
  Result<std::vector<const SlotEntry*>> bins_of(std::string_view sku) const;
  const std::vector<SlotEntry>& all() const { return entries_; }
  // Distinct SKUs in first-seen order, with their popularity (default 1).
  const std::vector<std::string>& skus() const { return skus_; }
  double popularity(size_t sku_index) const { return popularity_[sku_index]; }
  const std::string& description(size_t sku_index) const { return descriptions_[sku_index]; }
  // The description of a SKU; "" for one without or not in the table.
  std::string_view description_of(std::string_view sku) const;
  bool has_descriptions() const { return described_ > 0; }
  std::optional<size_t> sku_index(std::string_view sku) const;
  // Same entries, SKU order, popularity weights and descriptions.
  friend bool operator==(const Slotting& a, const Slotting& b) {
    return a.entries_ == b.entries_ && a.skus_ == b.skus_ && a.popularity_ == b.popularity_ &&
           a.descriptions_ == b.descriptions_;
  }

 private:
  std::vector<SlotEntry> entries_;
  std::vector<std::string> skus_;
  std::vector<double> popularity_;
  std::vector<std::string> descriptions_;
  size_t described_ = 0;  // SKUs with a description
  std::unordered_map<std::string, size_t> sku_index_;
  std::unordered_map<std::string, std::vector<size_t>> entries_by_sku_;
};

enum class StationKind { kInduction, kPacking, kCharging };
std::string_view to_string(StationKind kind);
Result<StationKind> parse_station_kind(std::string_view text);

struct Station {
  std::string name;  // unique, e.g. "induction-1"
  StationKind kind = StationKind::kInduction;
  FiducialId fiducial;
  friend bool operator==(const Station&, const Station&) = default;
};

// A pick aisle: the free corridor between two shelf faces. S-shape routing
// and reports use it; imported maps may have none.
struct Aisle {
  int number = 0;  // as in bin codes (1-based)
  Rect corridor;   // the free space of the aisle
  friend bool operator==(const Aisle&, const Aisle&) = default;
};

// A raster base map (from a ROS map_server import): occupancy in the map's
// own resolution. Row 0 is the *bottom* of the map (already flipped).
struct RasterMap {
  double resolution = 0.05;  // metres per pixel
  Point2 origin;             // world position of the lower-left pixel corner
  int width = 0, height = 0;
  // 0 = free, 100 = occupied, -1 = unknown (trinary).
  std::vector<int8_t> cells;
  int8_t at(int col, int row) const { return cells[static_cast<size_t>(row) * width + col]; }
  friend bool operator==(const RasterMap&, const RasterMap&) = default;
};

// Where each fiducial was given ("site/fiducials.csv:4", "site.yaml:12:5"),
// for messages that name it; empty for a generated layout. Not part of a
// model's value: models that differ only here are equal.
struct RecordOrigins {
  std::unordered_map<uint32_t, std::string> fiducials;  // by fiducial id
  friend bool operator==(const RecordOrigins&, const RecordOrigins&) { return true; }
  // " (fiducials.csv:4)" for a message prefixed with `source` (the layout
  // folder, or a file beside the table): the folder is not said twice. ""
  // when the fiducial's origin is not known.
  std::string of_fiducial(uint32_t id, std::string_view source) const;
};

struct Warehouse {
  std::string name;
  Rect bounds;  // the map extent, normally from (0,0)
  std::vector<Rect> shelves;
  std::vector<Rect> walls;
  std::vector<Rect> obstacles;
  std::optional<RasterMap> raster;  // set for imported SLAM maps
  std::vector<Aisle> aisles;
  FiducialTable fiducials;
  BinTable bins;
  std::vector<Station> stations;
  Slotting slotting;
  RecordOrigins origins;

  // The lookup chain, FIG. 8. The first bin holding the SKU is used.
  Result<FiducialId> fiducial_of_sku(std::string_view sku) const;
  Result<Pose> pose_of_sku(std::string_view sku) const;
  Result<Pose> pose_of_bin(std::string_view bin_code) const;

  std::vector<const Station*> stations_of(StationKind kind) const;
  const Station* station(std::string_view name) const;

  // Every field equal (tables compared in order). For the round-trip test;
  // describe_difference() (layout_io.h) says where two models differ.
  friend bool operator==(const Warehouse&, const Warehouse&) = default;
};

}  // namespace fleetpick
