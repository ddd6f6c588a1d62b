#include "fleetpick/warehouse/model.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <filesystem>

namespace fleetpick {

std::string RecordOrigins::of_fiducial(uint32_t id, std::string_view source) const {
  const auto it = fiducials.find(id);
  if (it == fiducials.end()) return "";
  std::string_view origin = it->second;
  const std::string folder = std::string(source) + "/";
  const std::string beside =
      std::filesystem::path(std::string(source)).parent_path().string() + "/";
  if (origin.starts_with(folder)) {
    origin.remove_prefix(folder.size());
  } else if (beside.size() > 1 && origin.starts_with(beside)) {
    origin.remove_prefix(beside.size());
  }
  return " (" + std::string(origin) + ")";
}

namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

int digits_value(std::string_view s) {
  int v = 0;
  for (char c : s) v = v * 10 + (c - '0');
  return v;
}

constexpr std::string_view kBinCodeForm =
    "expected 'L' + 2-digit aisle (01-99) + 3-digit bay (001-999) + bin letter A-Z, e.g. "
    "L01001A";

}  // namespace

std::string BinCode::str() const { return fmt::format("L{:02}{:03}{}", aisle, bay, bin); }

std::string BinCode::shelf_location() const { return fmt::format("L{:02}{:03}", aisle, bay); }

Result<BinCode> parse_bin_code(std::string_view text) {
  const auto bad = [&](std::string_view why) {
    return Error{fmt::format("bad bin code '{}': {}; {}", text, why, kBinCodeForm)};
  };
  if (text.size() != 7) return bad(fmt::format("{} characters instead of 7", text.size()));
  if (text[0] != 'L') return bad("it does not start with 'L'");
  for (size_t i = 1; i < 6; ++i)
    if (!is_digit(text[i])) return bad(fmt::format("character {} is not a digit", i + 1));
  if (text[6] < 'A' || text[6] > 'Z') return bad("the last character is not a letter A-Z");
  BinCode code{digits_value(text.substr(1, 2)), digits_value(text.substr(3, 3)), text[6]};
  if (code.aisle < 1) return bad("aisle 00 is not allowed");
  if (code.bay < 1) return bad("bay 000 is not allowed");
  return code;
}

// ---------------------------------------------------------------- fiducials

Status FiducialTable::add(Fiducial fiducial) {
  if (index_.count(fiducial.id))
    return Error{fmt::format("duplicate fiducial id {} in the fiducial table", fiducial.id.value)};
  index_.emplace(fiducial.id, fiducials_.size());
  fiducials_.push_back(fiducial);
  return {};
}

Result<Pose> FiducialTable::pose(FiducialId id) const {
  auto it = index_.find(id);
  if (it == index_.end())
    return Error{fmt::format("fiducial {} not found in the fiducial table", id.value)};
  return fiducials_[it->second].pose;
}

std::optional<size_t> FiducialTable::index_of(FiducialId id) const {
  auto it = index_.find(id);
  if (it == index_.end()) return std::nullopt;
  return it->second;
}

// --------------------------------------------------------------------- bins

Status BinTable::add(BinLocation bin) {
  std::string key = bin.code.str();
  if (index_.count(key)) return Error{fmt::format("duplicate bin '{}' in the bin table", key)};
  index_.emplace(std::move(key), bins_.size());
  bins_.push_back(bin);
  return {};
}

const BinLocation* BinTable::find(std::string_view bin_code) const {
  auto it = index_.find(std::string(bin_code));
  return it == index_.end() ? nullptr : &bins_[it->second];
}

Result<FiducialId> BinTable::fiducial_of(std::string_view bin_code) const {
  if (const BinLocation* b = find(bin_code)) return b->fiducial;
  return Error{fmt::format("bin '{}' not found in the bin table", bin_code)};
}

// ----------------------------------------------------------------- slotting

Status Slotting::add(SlotEntry entry) {
  if (entry.sku.empty()) return Error{fmt::format("empty SKU for bin '{}'", entry.bin)};
  auto& list = entries_by_sku_[entry.sku];
  for (size_t i : list) {
    if (entries_[i].bin == entry.bin)
      return Error{fmt::format("SKU '{}' is slotted in bin '{}' twice in the slotting table",
                               entry.sku, entry.bin)};
  }
  if (!sku_index_.count(entry.sku)) {
    sku_index_.emplace(entry.sku, skus_.size());
    skus_.push_back(entry.sku);
    popularity_.push_back(1.0);
    descriptions_.emplace_back();
  }
  list.push_back(entries_.size());
  entries_.push_back(std::move(entry));
  return {};
}

Status Slotting::set_popularity(std::string_view sku, double weight) {
  auto i = sku_index(sku);
  if (!i) return Error{fmt::format("SKU '{}' not found in the slotting table", sku)};
  if (!(weight >= 0) || !std::isfinite(weight))
    return Error{
        fmt::format("SKU '{}': popularity must be a finite number >= 0, got {}", sku, weight)};
  popularity_[*i] = weight;
  return {};
}

namespace {
// Why `text` is not a description a screen can show, or "" if it is: valid
// UTF-8 (no overlong forms or surrogates) without control characters.
std::string description_problem(std::string_view text) {
  if (text.size() > Slotting::kMaxDescriptionBytes)
    return fmt::format("{} bytes, at most {}", text.size(), Slotting::kMaxDescriptionBytes);
  for (size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7f)
      return fmt::format("a control character (0x{:02x}) at byte {}", c, i);
    size_t length = 1;
    uint32_t code = c;
    if (c >= 0xf0 && c <= 0xf4) {
      length = 4;
      code = c & 0x07;
    } else if (c >= 0xe0 && c < 0xf0) {
      length = 3;
      code = c & 0x0f;
    } else if (c >= 0xc2 && c < 0xe0) {
      length = 2;
      code = c & 0x1f;
    } else if (c >= 0x80) {  // a continuation byte, 0xc0, 0xc1 or 0xf5..0xff
      return fmt::format("not UTF-8 (byte 0x{:02x} at {})", c, i);
    }
    if (i + length > text.size()) return fmt::format("not UTF-8 (cut short at byte {})", i);
    for (size_t k = 1; k < length; ++k) {
      const auto next = static_cast<unsigned char>(text[i + k]);
      if ((next & 0xc0) != 0x80) return fmt::format("not UTF-8 (byte 0x{:02x} at {})", next, i + k);
      code = (code << 6) | (next & 0x3f);
    }
    const bool overlong = (length == 3 && code < 0x800) || (length == 4 && code < 0x10000);
    if (overlong || code > 0x10ffff || (code >= 0xd800 && code <= 0xdfff))
      return fmt::format("not UTF-8 (bytes {}..{})", i, i + length - 1);
    if (code >= 0x80 && code < 0xa0)
      return fmt::format("a control character (U+{:04X}) at byte {}", code, i);
    i += length;
  }
  return "";
}
}  // namespace

Status Slotting::set_description(std::string_view sku, std::string description) {
  auto i = sku_index(sku);
  if (!i) return Error{fmt::format("SKU '{}' not found in the slotting table", sku)};
  if (std::string problem = description_problem(description); !problem.empty())
    return Error{
        fmt::format("SKU '{}': description: expected printable UTF-8 text, got {}", sku, problem)};
  const bool had = !descriptions_[*i].empty(), has = !description.empty();
  if (had != has) described_ = has ? described_ + 1 : described_ - 1;
  descriptions_[*i] = std::move(description);
  return {};
}

std::string_view Slotting::description_of(std::string_view sku) const {
  const auto i = sku_index(sku);
  return i ? std::string_view(descriptions_[*i]) : std::string_view();
}

Result<std::vector<const SlotEntry*>> Slotting::bins_of(std::string_view sku) const {
  auto it = entries_by_sku_.find(std::string(sku));
  if (it == entries_by_sku_.end())
    return Error{fmt::format("SKU '{}' not found in the slotting table", sku)};
  std::vector<const SlotEntry*> out;
  out.reserve(it->second.size());
  for (size_t i : it->second) out.push_back(&entries_[i]);
  return out;
}

std::optional<size_t> Slotting::sku_index(std::string_view sku) const {
  auto it = sku_index_.find(std::string(sku));
  if (it == sku_index_.end()) return std::nullopt;
  return it->second;
}

// ----------------------------------------------------------------- stations

std::string_view to_string(StationKind kind) {
  switch (kind) {
    case StationKind::kInduction:
      return "induction";
    case StationKind::kPacking:
      return "packing";
    case StationKind::kCharging:
      return "charging";
  }
  return "unknown";
}

Result<StationKind> parse_station_kind(std::string_view text) {
  if (text == "induction") return StationKind::kInduction;
  if (text == "packing") return StationKind::kPacking;
  if (text == "charging") return StationKind::kCharging;
  return Error{fmt::format("expected one of induction, packing, charging, got '{}'", text)};
}

// ------------------------------------------------------------ lookup chain

Result<FiducialId> Warehouse::fiducial_of_sku(std::string_view sku) const {
  auto entries = slotting.bins_of(sku);
  if (!entries) return entries.error();
  if (entries->empty()) return Error{fmt::format("SKU '{}' has no bin in the slotting table", sku)};
  const std::string& bin = entries->front()->bin;
  auto fid = bins.fiducial_of(bin);
  if (!fid)
    return Error{
        fmt::format("SKU '{}' is slotted in bin '{}', but bin '{}' not found in the "
                    "bin table",
                    sku, bin, bin)};
  return *fid;
}

Result<Pose> Warehouse::pose_of_sku(std::string_view sku) const {
  auto fid = fiducial_of_sku(sku);
  if (!fid) return fid.error();
  auto pose = fiducials.pose(*fid);
  if (!pose) {
    const std::string& bin = slotting.bins_of(sku).value().front()->bin;
    return Error{
        fmt::format("SKU '{}' -> bin '{}' -> fiducial {}, but fiducial {} not found in "
                    "the fiducial table",
                    sku, bin, fid->value, fid->value)};
  }
  return *pose;
}

Result<Pose> Warehouse::pose_of_bin(std::string_view bin_code) const {
  auto fid = bins.fiducial_of(bin_code);
  if (!fid) return fid.error();
  auto pose = fiducials.pose(*fid);
  if (!pose)
    return Error{
        fmt::format("bin '{}' -> fiducial {}, but fiducial {} not found in the fiducial "
                    "table",
                    bin_code, fid->value, fid->value)};
  return *pose;
}

std::vector<const Station*> Warehouse::stations_of(StationKind kind) const {
  std::vector<const Station*> out;
  for (const Station& s : stations)
    if (s.kind == kind) out.push_back(&s);
  return out;
}

const Station* Warehouse::station(std::string_view name) const {
  for (const Station& s : stations)
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace fleetpick
