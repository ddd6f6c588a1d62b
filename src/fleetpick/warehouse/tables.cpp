#include "fleetpick/warehouse/tables.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>
#include <unordered_map>

namespace fleetpick {

namespace {

// "{}" is fmt's shortest representation that parses back to the same double.
void append_number(std::string& out, double v) { fmt::format_to(std::back_inserter(out), "{}", v); }

// Coordinates beyond 100 km are typing errors, not sites: refused with the
// column named, like any bad number. A yaw is radians, one turn either way
// (0..2 pi and -pi..pi are both common); 90 or 180 is degrees.
constexpr double kMaxCoordinateM = 100'000;
constexpr double kMaxYawRad = 6.2832;
constexpr int64_t kMaxBinQuantity = 1'000'000'000;
constexpr double kMaxPopularity = 1e12;

Result<double> number_in(const CsvTable& csv, const CsvRow& row, size_t col, double lo, double hi,
                         std::string_view what) {
  auto v = csv.number(row, col);
  if (!v) return v.error();
  if (*v < lo || *v > hi)
    return Error{fmt::format("{}:{}: column '{}': expected {} in {}..{}, got {}", csv.source,
                             row.line, csv.header[col], what, lo, hi, *v)};
  return v;
}

Result<FiducialId> fiducial_id_field(const CsvTable& csv, const CsvRow& row, size_t col) {
  auto v = csv.integer(row, col);
  if (!v) return v.error();
  if (*v < 1 || *v > 4294967295LL)
    return Error{
        fmt::format("{}:{}: column '{}': expected a positive fiducial id "
                    "(1..4294967295), got {}",
                    csv.source, row.line, csv.header[col], *v)};
  return FiducialId{static_cast<uint32_t>(*v)};
}

std::string source_or(std::string_view s, std::string_view fallback) {
  return std::string(s.empty() ? fallback : s);
}

}  // namespace

std::string fiducials_to_csv(const FiducialTable& table) {
  std::string out = "fiducial_id,x,y,z,qx,qy,qz,qw\n";
  out.reserve(table.size() * 64);
  for (const Fiducial& f : table.all()) {
    fmt::format_to(std::back_inserter(out), "{}", f.id.value);
    for (double v : {f.pose.x, f.pose.y, f.pose.z, f.pose.orientation.x, f.pose.orientation.y,
                     f.pose.orientation.z, f.pose.orientation.w}) {
      out += ',';
      append_number(out, v);
    }
    out += '\n';
  }
  return out;
}

std::string bins_to_csv(const BinTable& table) {
  std::string out = "bin,fiducial_id\n";
  out.reserve(table.size() * 16);
  for (const BinLocation& b : table.all())
    fmt::format_to(std::back_inserter(out), "{},{}\n", b.code.str(), b.fiducial.value);
  return out;
}

std::string stations_to_csv(const std::vector<Station>& stations) {
  std::string out = "name,kind,fiducial_id\n";
  for (const Station& s : stations)
    fmt::format_to(std::back_inserter(out), "{},{},{}\n", csv_escape(s.name), to_string(s.kind),
                   s.fiducial.value);
  return out;
}

std::string slotting_to_csv(const Slotting& slotting) {
  // The description column only when some SKU has one: a site without
  // descriptions exports as before.
  const bool described = slotting.has_descriptions();
  std::string out =
      described ? "sku,bin,quantity,popularity,description\n" : "sku,bin,quantity,popularity\n";
  out.reserve(slotting.all().size() * 40);
  for (const SlotEntry& e : slotting.all()) {
    fmt::format_to(std::back_inserter(out), "{},{},{},", csv_escape(e.sku), csv_escape(e.bin),
                   e.quantity);
    const size_t sku = *slotting.sku_index(e.sku);
    append_number(out, slotting.popularity(sku));
    if (described) {
      out += ',';
      out += csv_escape(slotting.description(sku));
    }
    out += '\n';
  }
  return out;
}

Result<FiducialTable> fiducials_from_csv(const CsvTable& csv) {
  auto id_col = csv.column("fiducial_id");
  auto x_col = csv.column("x");
  auto y_col = csv.column("y");
  for (const auto* c : {&id_col, &x_col, &y_col})
    if (!c->ok()) return c->error();
  const auto z_col = csv.find_column("z");
  const auto yaw_col = csv.find_column("yaw");
  const std::optional<size_t> q[4] = {csv.find_column("qx"), csv.find_column("qy"),
                                      csv.find_column("qz"), csv.find_column("qw")};
  const int q_present = (q[0] ? 1 : 0) + (q[1] ? 1 : 0) + (q[2] ? 1 : 0) + (q[3] ? 1 : 0);
  if (q_present != 0 && q_present != 4)
    return Error{fmt::format("{}:1: expected all of the columns qx,qy,qz,qw or none", csv.source)};
  if (q_present == 4 && yaw_col)
    return Error{fmt::format("{}:1: give the orientation either as qx,qy,qz,qw or as yaw, not both",
                             csv.source)};

  FiducialTable table;
  std::unordered_map<uint32_t, size_t> first_line;
  for (const CsvRow& row : csv.rows) {
    auto id = fiducial_id_field(csv, row, *id_col);
    if (!id) return id.error();
    auto [it, inserted] = first_line.emplace(id->value, row.line);
    if (!inserted)
      return Error{fmt::format("{}:{}: duplicate fiducial id {} (first defined on line {})",
                               csv.source, row.line, id->value, it->second)};
    Pose pose;
    auto x = number_in(csv, row, *x_col, -kMaxCoordinateM, kMaxCoordinateM, "a coordinate (m)");
    if (!x) return x.error();
    auto y = number_in(csv, row, *y_col, -kMaxCoordinateM, kMaxCoordinateM, "a coordinate (m)");
    if (!y) return y.error();
    pose.x = *x;
    pose.y = *y;
    if (z_col) {
      auto z = number_in(csv, row, *z_col, -kMaxCoordinateM, kMaxCoordinateM, "a coordinate (m)");
      if (!z) return z.error();
      pose.z = *z;
    }
    if (q_present == 4) {
      double v[4];
      for (int k = 0; k < 4; ++k) {
        auto n = number_in(csv, row, *q[k], -2, 2, "a quaternion component");
        if (!n) return n.error();
        v[k] = *n;
      }
      const double norm = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]);
      if (std::abs(norm - 1) > 1e-3)
        return Error{
            fmt::format("{}:{}: fiducial {}: expected a unit quaternion "
                        "(qx,qy,qz,qw), got length {}",
                        csv.source, row.line, id->value, norm)};
      pose.orientation = Quaternion{v[0], v[1], v[2], v[3]};
    } else if (yaw_col) {
      auto yaw = number_in(csv, row, *yaw_col, -kMaxYawRad, kMaxYawRad, "a yaw (rad)");
      if (!yaw) {
        const auto written = csv.number(row, *yaw_col);
        if (!written || std::abs(*written) > 360) return yaw.error();
        return Error{fmt::format("{} ({} looks like degrees: write {:.6g} rad)",
                                 yaw.error().message, *written, *written * std::numbers::pi / 180)};
      }
      pose.orientation = quaternion_from_yaw(*yaw);
    }
    if (auto s = table.add(Fiducial{*id, pose}); !s)
      return Error{fmt::format("{}:{}: {}", csv.source, row.line, s.error().message)};
  }
  return table;
}

Result<BinTable> bins_from_csv(const CsvTable& csv, const FiducialTable& fiducials,
                               std::string_view fiducials_source) {
  auto bin_col = csv.column("bin");
  if (!bin_col) return bin_col.error();
  auto fid_col = csv.column("fiducial_id");
  if (!fid_col) return fid_col.error();
  const std::string fsrc = source_or(fiducials_source, "the fiducial table");
  BinTable table;
  std::unordered_map<std::string, size_t> first_line;
  for (const CsvRow& row : csv.rows) {
    const std::string& text = csv.text(row, *bin_col);
    auto code = parse_bin_code(text);
    if (!code)
      return Error{
          fmt::format("{}:{}: column 'bin': {}", csv.source, row.line, code.error().message)};
    auto [it, inserted] = first_line.emplace(text, row.line);
    if (!inserted)
      return Error{fmt::format("{}:{}: duplicate bin '{}' (first defined on line {})", csv.source,
                               row.line, text, it->second)};
    auto fid = fiducial_id_field(csv, row, *fid_col);
    if (!fid) return fid.error();
    if (!fiducials.index_of(*fid))
      return Error{fmt::format("{}:{}: bin '{}': unknown fiducial {} (not in {})", csv.source,
                               row.line, text, fid->value, fsrc)};
    if (auto s = table.add(BinLocation{*code, *fid}); !s)
      return Error{fmt::format("{}:{}: {}", csv.source, row.line, s.error().message)};
  }
  return table;
}

Result<std::vector<Station>> stations_from_csv(const CsvTable& csv, const FiducialTable& fiducials,
                                               std::string_view fiducials_source) {
  auto name_col = csv.column("name");
  if (!name_col) return name_col.error();
  auto kind_col = csv.column("kind");
  if (!kind_col) return kind_col.error();
  auto fid_col = csv.column("fiducial_id");
  if (!fid_col) return fid_col.error();
  const std::string fsrc = source_or(fiducials_source, "the fiducial table");
  std::vector<Station> out;
  std::map<std::string, size_t> first_line;
  for (const CsvRow& row : csv.rows) {
    const std::string& name = csv.text(row, *name_col);
    if (name.empty())
      return Error{fmt::format("{}:{}: column 'name': expected a station name, got ''", csv.source,
                               row.line)};
    auto [it, inserted] = first_line.emplace(name, row.line);
    if (!inserted)
      return Error{fmt::format("{}:{}: duplicate station name '{}' (first defined on line {})",
                               csv.source, row.line, name, it->second)};
    auto kind = parse_station_kind(csv.text(row, *kind_col));
    if (!kind)
      return Error{
          fmt::format("{}:{}: column 'kind': {}", csv.source, row.line, kind.error().message)};
    auto fid = fiducial_id_field(csv, row, *fid_col);
    if (!fid) return fid.error();
    if (!fiducials.index_of(*fid))
      return Error{fmt::format("{}:{}: station '{}': unknown fiducial {} (not in {})", csv.source,
                               row.line, name, fid->value, fsrc)};
    out.push_back(Station{name, *kind, *fid});
  }
  return out;
}

Result<Slotting> slotting_from_csv(const CsvTable& csv, const BinTable& bins,
                                   std::string_view bins_source) {
  auto sku_col = csv.column("sku");
  if (!sku_col) return sku_col.error();
  auto bin_col = csv.column("bin");
  if (!bin_col) return bin_col.error();
  auto qty_col = csv.column("quantity");
  if (!qty_col) return qty_col.error();
  const auto pop_col = csv.find_column("popularity");
  const auto description_col = csv.find_column("description");
  const std::string bsrc = source_or(bins_source, "the bin table");
  Slotting slotting;
  struct Seen {
    double popularity;
    size_t line;
    size_t description_line = 0;  // the row that gave its description; 0: none yet
  };
  std::unordered_map<std::string, Seen> seen;
  for (const CsvRow& row : csv.rows) {
    const std::string& sku = csv.text(row, *sku_col);
    const std::string& bin = csv.text(row, *bin_col);
    if (sku.empty())
      return Error{
          fmt::format("{}:{}: column 'sku': expected a SKU code, got ''", csv.source, row.line)};
    // As the WMS API takes SKUs (server/json_io): compared byte for byte, so
    // a padded one could never be ordered.
    if (sku.front() == ' ' || sku.back() == ' ')
      return Error{fmt::format(
          "{}:{}: column 'sku': expected a SKU code without leading or trailing spaces, got '{}'",
          csv.source, row.line, sku)};
    if (auto code = parse_bin_code(bin); !code)
      return Error{
          fmt::format("{}:{}: column 'bin': {}", csv.source, row.line, code.error().message)};
    if (!bins.find(bin))
      return Error{fmt::format("{}:{}: SKU '{}': bin '{}' not found in the bin table ({})",
                               csv.source, row.line, sku, bin, bsrc)};
    auto qty = csv.integer(row, *qty_col);
    if (!qty) return qty.error();
    if (*qty < 0 || *qty > kMaxBinQuantity)
      return Error{fmt::format("{}:{}: column 'quantity': expected a count in 0..{}, got {}",
                               csv.source, row.line, kMaxBinQuantity, *qty)};
    double popularity = 1.0;
    if (pop_col) {
      auto p = csv.number(row, *pop_col);
      if (!p) return p.error();
      if (*p < 0 || *p > kMaxPopularity)
        return Error{fmt::format("{}:{}: column 'popularity': expected a weight in 0..{}, got {}",
                                 csv.source, row.line, kMaxPopularity, *p)};
      popularity = *p;
    }
    auto [it, inserted] = seen.emplace(sku, Seen{popularity, row.line});
    if (!inserted && it->second.popularity != popularity)
      return Error{fmt::format("{}:{}: SKU '{}': popularity {} differs from {} on line {}",
                               csv.source, row.line, sku, popularity, it->second.popularity,
                               it->second.line)};
    if (auto s = slotting.add(SlotEntry{sku, bin, *qty}); !s)
      return Error{fmt::format("{}:{}: {}", csv.source, row.line, s.error().message)};
    if (inserted) {
      if (auto s = slotting.set_popularity(sku, popularity); !s)
        return Error{fmt::format("{}:{}: {}", csv.source, row.line, s.error().message)};
    }
    // A SKU's rows agree on the description they give; an empty cell gives
    // none (a SKU in several bins may carry it on one row only).
    if (!description_col) continue;
    if (const std::string& description = csv.text(row, *description_col); !description.empty()) {
      const std::string_view before = slotting.description_of(sku);
      if (it->second.description_line != 0 && before != description)
        return Error{fmt::format(
            "{}:{}: column 'description': SKU '{}': expected the description of line {} ('{}'), "
            "got '{}'",
            csv.source, row.line, sku, it->second.description_line, before, description)};
      if (auto s = slotting.set_description(sku, description); !s)
        return Error{fmt::format("{}:{}: column 'description': {}", csv.source, row.line,
                                 s.error().message)};
      it->second.description_line = row.line;
    }
  }
  return slotting;
}

Status import_tables(Warehouse& warehouse, const TableFiles& files) {
  FiducialTable fiducials = warehouse.fiducials;
  std::string fsrc = "the fiducial table";
  if (files.fiducials) {
    auto csv = read_csv_file(*files.fiducials);
    if (!csv) return csv.error();
    auto t = fiducials_from_csv(*csv);
    if (!t) return t.error();
    fiducials = std::move(*t);
    fsrc = *files.fiducials;
    // Each fiducial's line, for validate_geometry's messages (the table
    // read above has checked every id).
    warehouse.origins.fiducials.clear();
    if (const auto id_col = csv->find_column("fiducial_id"))
      for (const CsvRow& row : csv->rows)
        if (const auto id = csv->integer(row, *id_col))
          warehouse.origins.fiducials[static_cast<uint32_t>(*id)] =
              fmt::format("{}:{}", csv->source, row.line);
  }
  BinTable bins = warehouse.bins;
  std::string bsrc = "the bin table";
  if (files.bins) {
    auto csv = read_csv_file(*files.bins);
    if (!csv) return csv.error();
    auto t = bins_from_csv(*csv, fiducials, fsrc);
    if (!t) return t.error();
    bins = std::move(*t);
    bsrc = *files.bins;
  }
  std::vector<Station> stations = warehouse.stations;
  if (files.stations) {
    auto csv = read_csv_file(*files.stations);
    if (!csv) return csv.error();
    auto t = stations_from_csv(*csv, fiducials, fsrc);
    if (!t) return t.error();
    stations = std::move(*t);
  }
  Slotting slotting = warehouse.slotting;
  if (files.slotting) {
    auto csv = read_csv_file(*files.slotting);
    if (!csv) return csv.error();
    auto t = slotting_from_csv(*csv, bins, bsrc);
    if (!t) return t.error();
    slotting = std::move(*t);
  }
  warehouse.fiducials = std::move(fiducials);
  warehouse.bins = std::move(bins);
  warehouse.stations = std::move(stations);
  warehouse.slotting = std::move(slotting);
  return {};
}

Status export_tables(const Warehouse& warehouse, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Error{fmt::format("{}: cannot create directory: {}", dir, ec.message())};
  const std::filesystem::path d(dir);
  if (auto s =
          write_text_file((d / "fiducials.csv").string(), fiducials_to_csv(warehouse.fiducials));
      !s)
    return s;
  if (auto s = write_text_file((d / "bins.csv").string(), bins_to_csv(warehouse.bins)); !s)
    return s;
  if (auto s = write_text_file((d / "stations.csv").string(), stations_to_csv(warehouse.stations));
      !s)
    return s;
  return write_text_file((d / "slotting.csv").string(), slotting_to_csv(warehouse.slotting));
}

}  // namespace fleetpick
