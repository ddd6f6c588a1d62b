#include "fleetpick/warehouse/layout_io.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>

#include "fleetpick/config/yaml.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/warehouse/ros_map.h"
#include "fleetpick/warehouse/tables.h"

namespace fleetpick {

namespace yu = yaml;
namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& base_dir, const std::string& p) {
  fs::path path(p);
  if (path.is_relative() && !base_dir.empty()) path = fs::path(base_dir) / path;
  return path.string();
}

Result<std::vector<Rect>> rect_list(const std::string& src, const YAML::Node& root,
                                    const char* key) {
  std::vector<Rect> out;
  const YAML::Node n = root[key];
  if (!n.IsDefined() || n.IsNull()) return out;
  if (!n.IsSequence())
    return yu::error_at(src, n, key,
                        fmt::format("expected a list of rectangles, got {}", yu::describe(n)));
  for (size_t i = 0; i < n.size(); ++i) {
    auto r = yu::rect(src, n[i], yu::index(key, i));
    if (!r) return r.error();
    out.push_back(*r);
  }
  return out;
}

Result<YAML::Node> optional_list(const std::string& src, const YAML::Node& root, const char* key) {
  const YAML::Node n = root[key];
  if (!n.IsDefined() || n.IsNull()) return YAML::Node(YAML::NodeType::Sequence);
  if (!n.IsSequence())
    return yu::error_at(src, n, key, fmt::format("expected a list, got {}", yu::describe(n)));
  return n;
}

Result<FiducialId> fiducial_id(const std::string& src, const YAML::Node& n,
                               const std::string& key) {
  auto v = yu::integer(src, n, key);
  if (!v) return v.error();
  if (*v < 1 || *v > 4294967295LL)
    return yu::error_at(src, n, key,
                        fmt::format("expected a positive fiducial id (1..4294967295), got {}", *v));
  return FiducialId{static_cast<uint32_t>(*v)};
}

Result<FiducialTable> inline_fiducials(const std::string& src, const YAML::Node& list) {
  FiducialTable table;
  std::map<uint32_t, size_t> first;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node f = list[i];
    const std::string key = yu::index("fiducials", i);
    if (auto s = yu::check_keys(src, f, key, {"id", "x", "y", "z", "yaw", "qx", "qy", "qz", "qw"});
        !s)
      return s.error();
    auto idn = yu::required(src, f, key, "id");
    if (!idn) return idn.error();
    auto id = fiducial_id(src, *idn, yu::join(key, "id"));
    if (!id) return id.error();
    if (auto [it, inserted] = first.emplace(id->value, i); !inserted)
      return yu::error_at(
          src, *idn, yu::join(key, "id"),
          fmt::format("duplicate fiducial id {} (first at fiducials[{}])", id->value, it->second));
    Pose pose;
    for (auto [name, field, need] : {std::tuple{"x", &pose.x, true}, std::tuple{"y", &pose.y, true},
                                     std::tuple{"z", &pose.z, false}}) {
      const YAML::Node v = f[name];
      if (!v.IsDefined()) {
        if (need) return yu::error_at(src, f, yu::join(key, name), "missing key");
        continue;
      }
      auto num = yu::number(src, v, yu::join(key, name));
      if (!num) return num.error();
      *field = *num;
    }
    const bool has_q =
        f["qx"].IsDefined() || f["qy"].IsDefined() || f["qz"].IsDefined() || f["qw"].IsDefined();
    if (has_q && f["yaw"].IsDefined())
      return yu::error_at(src, f, key, "give the orientation as qx,qy,qz,qw or as yaw, not both");
    if (has_q) {
      double q[4];
      const char* names[4] = {"qx", "qy", "qz", "qw"};
      for (int k = 0; k < 4; ++k) {
        auto c = yu::required(src, f, key, names[k]);
        if (!c) return c.error();
        auto num = yu::number(src, *c, yu::join(key, names[k]));
        if (!num) return num.error();
        q[k] = *num;
      }
      const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      if (std::abs(norm - 1) > 1e-3)
        return yu::error_at(src, f, key,
                            fmt::format("expected a unit quaternion, got length {}", norm));
      pose.orientation = Quaternion{q[0], q[1], q[2], q[3]};
    } else if (f["yaw"].IsDefined()) {
      auto yaw = yu::number(src, f["yaw"], yu::join(key, "yaw"));
      if (!yaw) return yaw.error();
      // As in fiducials.csv: radians, one turn either way; 90 is degrees.
      if (std::abs(*yaw) > 6.2832)
        return yu::error_at(
            src, f["yaw"], yu::join(key, "yaw"),
            std::abs(*yaw) <= 360
                ? fmt::format("expected radians in -6.2832..6.2832, got {} (it looks like degrees: "
                              "write {:.6g})",
                              *yaw, *yaw * std::numbers::pi / 180)
                : fmt::format("expected radians in -6.2832..6.2832, got {}", *yaw));
      pose.orientation = quaternion_from_yaw(*yaw);
    }
    if (auto s = table.add(Fiducial{*id, pose}); !s)
      return yu::error_at(src, f, key, s.error().message);
  }
  return table;
}

// The entry's `fiducial` key: present, a valid id, and in the fiducial table.
// `what` names the entry in the message (e.g. "bin 'L01001A'").
Result<FiducialId> known_fiducial(const std::string& src, const YAML::Node& entry,
                                  const std::string& key, const std::string& what,
                                  const FiducialTable& fiducials, const std::string& fsrc) {
  auto fn = yu::required(src, entry, key, "fiducial");
  if (!fn) return fn.error();
  auto fid = fiducial_id(src, *fn, yu::join(key, "fiducial"));
  if (!fid) return fid.error();
  if (!fiducials.index_of(*fid))
    return yu::error_at(src, *fn, yu::join(key, "fiducial"),
                        fmt::format("{}: unknown fiducial {} (not in {})", what, fid->value, fsrc));
  return *fid;
}

Result<BinTable> inline_bins(const std::string& src, const YAML::Node& list,
                             const FiducialTable& fiducials, const std::string& fsrc) {
  BinTable table;
  std::map<std::string, size_t> first;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node b = list[i];
    const std::string key = yu::index("bins", i);
    if (auto s = yu::check_keys(src, b, key, {"bin", "fiducial"}); !s) return s.error();
    auto bn = yu::required(src, b, key, "bin");
    if (!bn) return bn.error();
    auto text = yu::string(src, *bn, yu::join(key, "bin"));
    if (!text) return text.error();
    auto code = parse_bin_code(*text);
    if (!code) return yu::error_at(src, *bn, yu::join(key, "bin"), code.error().message);
    if (auto [it, inserted] = first.emplace(*text, i); !inserted)
      return yu::error_at(src, *bn, yu::join(key, "bin"),
                          fmt::format("duplicate bin '{}' (first at bins[{}])", *text, it->second));
    auto fid = known_fiducial(src, b, key, fmt::format("bin '{}'", *text), fiducials, fsrc);
    if (!fid) return fid.error();
    if (auto s = table.add(BinLocation{*code, *fid}); !s)
      return yu::error_at(src, b, key, s.error().message);
  }
  return table;
}

Result<std::vector<Station>> inline_stations(const std::string& src, const YAML::Node& list,
                                             const FiducialTable& fiducials,
                                             const std::string& fsrc) {
  std::vector<Station> out;
  std::map<std::string, size_t> first;
  for (size_t i = 0; i < list.size(); ++i) {
    const YAML::Node s = list[i];
    const std::string key = yu::index("stations", i);
    if (auto st = yu::check_keys(src, s, key, {"name", "kind", "fiducial"}); !st) return st.error();
    auto nn = yu::required(src, s, key, "name");
    if (!nn) return nn.error();
    auto name = yu::string(src, *nn, yu::join(key, "name"));
    if (!name) return name.error();
    if (name->empty())
      return yu::error_at(src, *nn, yu::join(key, "name"), "expected a station name, got ''");
    if (auto [it, inserted] = first.emplace(*name, i); !inserted)
      return yu::error_at(
          src, *nn, yu::join(key, "name"),
          fmt::format("duplicate station name '{}' (first at stations[{}])", *name, it->second));
    auto kn = yu::required(src, s, key, "kind");
    if (!kn) return kn.error();
    auto kind_text = yu::string(src, *kn, yu::join(key, "kind"));
    if (!kind_text) return kind_text.error();
    auto kind = parse_station_kind(*kind_text);
    if (!kind) return yu::error_at(src, *kn, yu::join(key, "kind"), kind.error().message);
    auto fid = known_fiducial(src, s, key, fmt::format("station '{}'", *name), fiducials, fsrc);
    if (!fid) return fid.error();
    out.push_back(Station{*name, *kind, *fid});
  }
  return out;
}

Result<Warehouse> parse_root(const YAML::Node& root, const std::string& src,
                             const std::string& base_dir) {
  if (auto s = yu::check_keys(src, root, "",
                              {"name", "bounds", "shelves", "walls", "obstacles", "aisles",
                               "stations", "ros_map", "tables", "fiducials", "bins"});
      !s)
    return s.error();
  Warehouse w;
  if (const YAML::Node n = root["name"]; n.IsDefined() && !n.IsNull()) {
    auto name = yu::string(src, n, "name");
    if (!name) return name.error();
    w.name = *name;
  } else {
    w.name = fs::path(base_dir).filename().string();
  }

  if (const YAML::Node n = root["ros_map"]; n.IsDefined() && !n.IsNull()) {
    auto p = yu::string(src, n, "ros_map");
    if (!p) return p.error();
    auto raster = load_ros_map(resolve(base_dir, *p));
    if (!raster) return yu::error_at(src, n, "ros_map", raster.error().message);
    w.bounds = raster_bounds(*raster);
    w.raster = std::move(*raster);
  }
  if (const YAML::Node n = root["bounds"]; n.IsDefined() && !n.IsNull()) {
    auto b = yu::rect(src, n, "bounds");
    if (!b) return b.error();
    w.bounds = *b;
  } else if (!w.raster) {
    return yu::error_at(src, root, "bounds", "missing key (needed unless ros_map is given)");
  }
  for (auto [key, list] : {std::pair{"shelves", &w.shelves}, std::pair{"walls", &w.walls},
                           std::pair{"obstacles", &w.obstacles}}) {
    auto rects = rect_list(src, root, key);
    if (!rects) return rects.error();
    *list = std::move(*rects);
  }
  auto aisles = optional_list(src, root, "aisles");
  if (!aisles) return aisles.error();
  for (size_t i = 0; i < aisles->size(); ++i) {
    const YAML::Node a = (*aisles)[i];
    const std::string key = yu::index("aisles", i);
    if (auto s = yu::check_keys(src, a, key, {"number", "corridor"}); !s) return s.error();
    auto num = yu::required(src, a, key, "number");
    if (!num) return num.error();
    auto number = yu::integer(src, *num, yu::join(key, "number"));
    if (!number) return number.error();
    if (*number < 1 || *number > 99)
      return yu::error_at(src, *num, yu::join(key, "number"),
                          fmt::format("expected an aisle number 1..99, got {}", *number));
    auto cor = yu::required(src, a, key, "corridor");
    if (!cor) return cor.error();
    auto corridor = yu::rect(src, *cor, yu::join(key, "corridor"));
    if (!corridor) return corridor.error();
    w.aisles.push_back(Aisle{static_cast<int>(*number), *corridor});
  }

  // Tables: from CSV files named under `tables`, or inline lists.
  TableFiles files;
  if (const YAML::Node t = root["tables"]; t.IsDefined() && !t.IsNull()) {
    if (auto s = yu::check_keys(src, t, "tables", {"fiducials", "bins", "slotting", "stations"});
        !s)
      return s.error();
    for (auto [key, slot] :
         {std::pair{"fiducials", &files.fiducials}, std::pair{"bins", &files.bins},
          std::pair{"slotting", &files.slotting}, std::pair{"stations", &files.stations}}) {
      if (const YAML::Node n = t[key]; n.IsDefined() && !n.IsNull()) {
        auto p = yu::string(src, n, yu::join("tables", key));
        if (!p) return p.error();
        *slot = resolve(base_dir, *p);
      }
    }
  }
  for (auto [key, file] : {std::pair{"fiducials", &files.fiducials}, std::pair{"bins", &files.bins},
                           std::pair{"stations", &files.stations}}) {
    if (root[key].IsDefined() && file->has_value())
      return yu::error_at(src, root[key], key,
                          fmt::format("given both inline and as tables.{}; use one", key));
  }

  std::string fsrc = src + " fiducials";
  if (files.fiducials) {
    if (auto s = import_tables(w, TableFiles{files.fiducials, {}, {}, {}}); !s) return s.error();
    fsrc = *files.fiducials;
  } else {
    auto list = optional_list(src, root, "fiducials");
    if (!list) return list.error();
    auto t = inline_fiducials(src, *list);
    if (!t) return t.error();
    w.fiducials = std::move(*t);
    // In list order, one per entry (inline_fiducials refused the rest).
    for (size_t i = 0; i < list->size() && i < w.fiducials.size(); ++i)
      w.origins.fiducials[w.fiducials.all()[i].id.value] = yu::where(src, (*list)[i]);
  }
  std::string bsrc = src + " bins";
  if (files.bins) {
    if (auto s = import_tables(w, TableFiles{{}, files.bins, {}, {}}); !s) return s.error();
    bsrc = *files.bins;
  } else {
    auto list = optional_list(src, root, "bins");
    if (!list) return list.error();
    auto t = inline_bins(src, *list, w.fiducials, fsrc);
    if (!t) return t.error();
    w.bins = std::move(*t);
  }
  if (files.stations) {
    if (auto s = import_tables(w, TableFiles{{}, {}, files.stations, {}}); !s) return s.error();
  } else {
    auto list = optional_list(src, root, "stations");
    if (!list) return list.error();
    auto t = inline_stations(src, *list, w.fiducials, fsrc);
    if (!t) return t.error();
    w.stations = std::move(*t);
  }
  if (files.slotting) {
    auto csv = read_csv_file(*files.slotting);
    if (!csv) return csv.error();
    auto t = slotting_from_csv(*csv, w.bins, bsrc);
    if (!t) return t.error();
    w.slotting = std::move(*t);
  }
  return w;
}

std::string yaml_quoted(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + '"';
}

std::string rect_yaml(const Rect& r) {
  return fmt::format("[{}, {}, {}, {}]", r.min_x, r.min_y, r.max_x, r.max_y);
}

void rect_list_yaml(std::string& out, const char* key, const std::vector<Rect>& rects) {
  if (rects.empty()) {
    fmt::format_to(std::back_inserter(out), "{}: []\n", key);
    return;
  }
  fmt::format_to(std::back_inserter(out), "{}:\n", key);
  for (const Rect& r : rects) fmt::format_to(std::back_inserter(out), "  - {}\n", rect_yaml(r));
}

}  // namespace

Result<Warehouse> parse_layout_yaml(std::string_view text, const std::string& source,
                                    const std::string& base_dir) {
  auto doc = yu::parse(text, source);
  if (!doc) return doc.error();
  try {
    return parse_root(*doc, source, base_dir);
  } catch (const YAML::Exception& e) {
    // Defensive: typed access above checks node kinds, but never let
    // yaml-cpp exceptions leave the module.
    return Error{fmt::format("{}:{}:{}: {}", source, e.mark.line + 1, e.mark.column + 1, e.msg)};
  }
}

Result<Warehouse> load_layout(const std::string& path) {
  std::error_code ec;
  std::string file = path;
  if (fs::is_directory(path, ec)) file = (fs::path(path) / "layout.yaml").string();
  auto text = read_text_file(file);
  if (!text) return text.error();
  std::string base = fs::path(file).parent_path().string();
  auto w = parse_layout_yaml(*text, file, base);
  if (w && w->name.empty()) w->name = fs::path(base).filename().string();
  return w;
}

std::string layout_to_yaml(const Warehouse& w) {
  std::string out = "# fleetpick layout (format: docs/layout.md)\n";
  fmt::format_to(std::back_inserter(out), "name: {}\n", yaml_quoted(w.name));
  fmt::format_to(std::back_inserter(out), "bounds: {}\n", rect_yaml(w.bounds));
  if (w.raster) out += "ros_map: map.yaml\n";
  rect_list_yaml(out, "shelves", w.shelves);
  rect_list_yaml(out, "walls", w.walls);
  rect_list_yaml(out, "obstacles", w.obstacles);
  if (w.aisles.empty()) {
    out += "aisles: []\n";
  } else {
    out += "aisles:\n";
    for (const Aisle& a : w.aisles)
      fmt::format_to(std::back_inserter(out), "  - {{number: {}, corridor: {}}}\n", a.number,
                     rect_yaml(a.corridor));
  }
  if (w.stations.empty()) {
    out += "stations: []\n";
  } else {
    out += "stations:\n";
    for (const Station& s : w.stations)
      fmt::format_to(std::back_inserter(out), "  - {{name: {}, kind: {}, fiducial: {}}}\n",
                     yaml_quoted(s.name), to_string(s.kind), s.fiducial.value);
  }
  out += "tables:\n  fiducials: fiducials.csv\n  bins: bins.csv\n  slotting: slotting.csv\n";
  return out;
}

Status save_layout(const Warehouse& w, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Error{fmt::format("{}: cannot create directory: {}", dir, ec.message())};
  const fs::path d(dir);
  if (w.raster) {
    if (auto s = save_ros_map(*w.raster, (d / "map.yaml").string(), "map.pgm"); !s) return s;
  }
  if (auto s = write_text_file((d / "fiducials.csv").string(), fiducials_to_csv(w.fiducials)); !s)
    return s;
  if (auto s = write_text_file((d / "bins.csv").string(), bins_to_csv(w.bins)); !s) return s;
  if (auto s = write_text_file((d / "slotting.csv").string(), slotting_to_csv(w.slotting)); !s)
    return s;
  return write_text_file((d / "layout.yaml").string(), layout_to_yaml(w));
}

std::optional<std::string> describe_difference(const Warehouse& a, const Warehouse& b) {
  const auto rect_s = [](const Rect& r) {
    return fmt::format("[{}, {}, {}, {}]", r.min_x, r.min_y, r.max_x, r.max_y);
  };
  if (a.name != b.name) return fmt::format("name: '{}' vs '{}'", a.name, b.name);
  if (a.bounds != b.bounds)
    return fmt::format("bounds: {} vs {}", rect_s(a.bounds), rect_s(b.bounds));
  for (auto [key, x, y] :
       {std::tuple{"shelves", &a.shelves, &b.shelves}, std::tuple{"walls", &a.walls, &b.walls},
        std::tuple{"obstacles", &a.obstacles, &b.obstacles}}) {
    if (x->size() != y->size())
      return fmt::format("{}: {} vs {} rectangles", key, x->size(), y->size());
    for (size_t i = 0; i < x->size(); ++i)
      if ((*x)[i] != (*y)[i])
        return fmt::format("{}[{}]: {} vs {}", key, i, rect_s((*x)[i]), rect_s((*y)[i]));
  }
  if (a.raster.has_value() != b.raster.has_value()) return std::string("raster: present vs absent");
  if (a.raster && !(*a.raster == *b.raster)) return std::string("raster: cells or geometry differ");
  if (a.aisles.size() != b.aisles.size())
    return fmt::format("aisles: {} vs {}", a.aisles.size(), b.aisles.size());
  for (size_t i = 0; i < a.aisles.size(); ++i)
    if (a.aisles[i] != b.aisles[i]) return fmt::format("aisles[{}] differ", i);
  const auto& fa = a.fiducials.all();
  const auto& fb = b.fiducials.all();
  if (fa.size() != fb.size()) return fmt::format("fiducials: {} vs {}", fa.size(), fb.size());
  for (size_t i = 0; i < fa.size(); ++i) {
    if (fa[i] != fb[i]) {
      const Pose& p = fa[i].pose;
      const Pose& q = fb[i].pose;
      return fmt::format(
          "fiducials[{}]: id {} ({}, {}, {}; {}, {}, {}, {}) vs id {} ({}, {}, {}; "
          "{}, {}, {}, {})",
          i, fa[i].id.value, p.x, p.y, p.z, p.orientation.x, p.orientation.y, p.orientation.z,
          p.orientation.w, fb[i].id.value, q.x, q.y, q.z, q.orientation.x, q.orientation.y,
          q.orientation.z, q.orientation.w);
    }
  }
  const auto& ba = a.bins.all();
  const auto& bb = b.bins.all();
  if (ba.size() != bb.size()) return fmt::format("bins: {} vs {}", ba.size(), bb.size());
  for (size_t i = 0; i < ba.size(); ++i)
    if (ba[i] != bb[i])
      return fmt::format("bins[{}]: {} -> {} vs {} -> {}", i, ba[i].code.str(),
                         ba[i].fiducial.value, bb[i].code.str(), bb[i].fiducial.value);
  if (a.stations.size() != b.stations.size())
    return fmt::format("stations: {} vs {}", a.stations.size(), b.stations.size());
  for (size_t i = 0; i < a.stations.size(); ++i)
    if (a.stations[i] != b.stations[i])
      return fmt::format("stations[{}]: '{}' vs '{}'", i, a.stations[i].name, b.stations[i].name);
  const auto& sa = a.slotting.all();
  const auto& sb = b.slotting.all();
  if (sa.size() != sb.size())
    return fmt::format("slotting: {} vs {} entries", sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i)
    if (sa[i] != sb[i])
      return fmt::format("slotting[{}]: {} in {} x{} vs {} in {} x{}", i, sa[i].sku, sa[i].bin,
                         sa[i].quantity, sb[i].sku, sb[i].bin, sb[i].quantity);
  for (size_t i = 0; i < a.slotting.skus().size(); ++i)
    if (a.slotting.popularity(i) != b.slotting.popularity(i))
      return fmt::format("slotting popularity of {}: {} vs {}", a.slotting.skus()[i],
                         a.slotting.popularity(i), b.slotting.popularity(i));
  if (a != b) return std::string("models differ");
  return std::nullopt;
}

}  // namespace fleetpick
