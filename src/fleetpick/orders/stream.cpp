#include "fleetpick/orders/stream.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>
#include <unordered_set>

#include "fleetpick/core/csv.h"

namespace fleetpick {

std::string_view to_string(LineFunction f) {
  switch (f) {
    case LineFunction::kPick:
      return "pick";
    case LineFunction::kPlace:
      return "place";
    case LineFunction::kMaintenance:
      return "maintenance";
  }
  return "pick";
}

Result<LineFunction> parse_line_function(std::string_view text) {
  if (text == "pick") return LineFunction::kPick;
  if (text == "place") return LineFunction::kPlace;
  if (text == "maintenance") return LineFunction::kMaintenance;
  return Error{fmt::format("expected one of pick, place, maintenance, got '{}'", text)};
}

AliasTable::AliasTable(const std::vector<double>& weights) {
  const size_t n = weights.size();
  prob_.assign(n, 0.0);
  alias_.assign(n, 0);
  if (n == 0) return;
  double total = 0;
  for (double w : weights) total += std::max(w, 0.0);
  std::vector<double> scaled(n);
  std::vector<uint32_t> small, large;
  for (size_t i = 0; i < n; ++i) {
    scaled[i] = total > 0 ? std::max(weights[i], 0.0) * static_cast<double>(n) / total : 1.0;
    (scaled[i] < 1.0 ? small : large).push_back(static_cast<uint32_t>(i));
  }
  while (!small.empty() && !large.empty()) {
    const uint32_t s = small.back();
    small.pop_back();
    const uint32_t l = large.back();
    prob_[s] = scaled[s];
    alias_[s] = l;
    scaled[l] = (scaled[l] + scaled[s]) - 1.0;
    if (scaled[l] < 1.0) {
      large.pop_back();
      small.push_back(l);
    }
  }
  for (uint32_t i : large) prob_[i] = 1.0;
  for (uint32_t i : small) prob_[i] = 1.0;  // rounding leftovers
}

size_t AliasTable::sample(Rng& rng) const {
  const auto n = static_cast<int64_t>(prob_.size());
  const auto column = static_cast<size_t>(rng.uniform_int(0, n - 1));
  return rng.uniform01() < prob_[column] ? column : alias_[column];
}

namespace {

LineFunction draw_function(const FunctionMix& mix, Rng& rng) {
  const double total = mix.pick + mix.place + mix.maintenance;
  if (total <= 0) return LineFunction::kPick;
  const double u = rng.uniform01() * total;
  if (u < mix.pick) return LineFunction::kPick;
  if (u < mix.pick + mix.place) return LineFunction::kPlace;
  return LineFunction::kMaintenance;
}

}  // namespace

// By hand, as fmt's "O{:07}" writes it: one per generated order, and fmt's
// format parsing was a twentieth of an M/M/c run.
std::string generated_order_id(uint32_t id) {
  char digits[16];
  char* end = digits + sizeof digits;
  char* p = end;
  for (uint64_t n = uint64_t{id} + 1; n > 0 || end - p < 7; n /= 10)
    *--p = static_cast<char>('0' + n % 10);
  *--p = 'O';
  return std::string(p, end);
}

namespace {

AliasTable popularity_table(const Warehouse& warehouse) {
  std::vector<double> weights(warehouse.slotting.skus().size());
  for (size_t i = 0; i < weights.size(); ++i) weights[i] = warehouse.slotting.popularity(i);
  return AliasTable(weights);
}

}  // namespace

Result<OrderGenerator> OrderGenerator::create(const OrderStreamDef& def, const Warehouse& warehouse,
                                              Millis horizon, uint64_t seed) {
  if (warehouse.slotting.skus().empty())
    return Error{"order generation: the slotting table has no SKUs"};
  if (!(def.orders_per_hour >= 0)) return Error{"orders.rate_per_hour: expected a number >= 0"};
  return OrderGenerator(def, warehouse, horizon, seed);
}

OrderGenerator::OrderGenerator(const OrderStreamDef& def, const Warehouse& warehouse,
                               Millis horizon, uint64_t seed)
    : def_(def),
      warehouse_(&warehouse),
      horizon_(horizon),
      seed_(seed),
      popularity_(popularity_table(warehouse)),
      pieces_(def.profile),
      arrivals_(seed, StreamKind::kOrderArrivals, 0) {
  if (pieces_.empty()) pieces_.push_back(RatePiece{Millis{0}, 1.0});
}

// Exact non-homogeneous Poisson process for a piecewise-constant rate:
// exponential gaps, restarted at each piece boundary (memorylessness). The
// draws are those of one pass over the pieces, whoever asks when.
std::optional<Millis> OrderGenerator::next_arrival() {
  for (; piece_ < pieces_.size(); ++piece_, piece_started_ = false) {
    const Millis begin = pieces_[piece_].from;
    const Millis end = piece_ + 1 < pieces_.size() ? pieces_[piece_ + 1].from : horizon_;
    const double rate_per_ms = def_.orders_per_hour * pieces_[piece_].factor / 3.6e6;
    if (rate_per_ms <= 0 || begin >= horizon_) continue;
    if (!piece_started_) {
      t_ = static_cast<double>(begin.count());
      piece_started_ = true;
    }
    t_ += -std::log(arrivals_.uniform_open0()) / rate_per_ms;
    if (t_ >= static_cast<double>(std::min(end, horizon_).count())) continue;
    return Millis{static_cast<int64_t>(t_)};
  }
  return std::nullopt;
}

Order OrderGenerator::draw_content(uint32_t id, Millis release) const {
  const auto& skus = warehouse_->slotting.skus();
  Order order;
  order.id = OrderId{id};
  order.release = release;
  Rng content(seed_, StreamKind::kOrderContent, id);
  order.external_id = generated_order_id(id);
  if (def_.due_after.count() > 0) order.due = order.release + def_.due_after;
  order.priority = content.uniform01() < def_.priority_share ? 1 : 0;
  int64_t lines = sample(def_.lines_per_order, content);
  lines = std::clamp<int64_t>(lines, 1, static_cast<int64_t>(skus.size()));
  order.lines.reserve(static_cast<size_t>(lines));
  auto chosen = [&](size_t sku) {
    return std::any_of(order.lines.begin(), order.lines.end(),
                       [&](const OrderLine& line) { return line.sku_index == sku; });
  };
  for (int64_t l = 0; l < lines; ++l) {
    // Distinct SKUs per order: redraw duplicates (bounded, then accept).
    size_t sku = popularity_.sample(content);
    for (int attempt = 0; attempt < 32 && chosen(sku); ++attempt) sku = popularity_.sample(content);
    if (chosen(sku)) continue;
    OrderLine line;
    line.sku = skus[sku];
    line.sku_index = static_cast<uint32_t>(sku);
    // Clipped to the ceiling a WMS line may have too: a long-tailed draw
    // (geometric, Poisson) must not fail a run or loop for ages per unit.
    line.quantity = std::clamp<int64_t>(sample(def_.units_per_line, content), 1, kMaxLineQuantity);
    line.function = draw_function(def_.functions, content);
    order.lines.push_back(std::move(line));
  }
  return order;
}

std::optional<Order> OrderGenerator::next() {
  const std::optional<Millis> release = next_arrival();
  if (!release) return std::nullopt;
  return draw_content(next_id_++, *release);
}

Result<std::vector<Order>> generate_orders(const OrderStreamDef& def, const Warehouse& warehouse,
                                           Millis horizon, uint64_t seed) {
  auto generator = OrderGenerator::create(def, warehouse, horizon, seed);
  if (!generator) return generator.error();
  std::vector<Order> orders;
  while (std::optional<Order> order = generator->next()) orders.push_back(std::move(*order));
  return orders;
}

namespace {

// "file:line: column 'x': expected <what>, got '<field>'": the raw text, so a
// value that overflowed or was rounded is shown as the user wrote it.
Error column_error(const CsvTable& table, const CsvRow& row, size_t column, std::string_view what) {
  return Error{fmt::format("{}:{}: column '{}': expected {}, got '{}'", table.source, row.line,
                           table.header[column], what, row.fields[column])};
}

// A finite number in [lo, hi]; checked before any conversion to Millis,
// which would overflow for e.g. 1e300.
Result<double> number_in(const CsvTable& table, const CsvRow& row, size_t column, double lo,
                         double hi, std::string_view unit) {
  auto v = table.number(row, column);
  if (!v || !(*v >= lo && *v <= hi))
    return column_error(table, row, column, fmt::format("{} in [{}, {}]", unit, lo, hi));
  return *v;
}

Result<int64_t> integer_in(const CsvTable& table, const CsvRow& row, size_t column, int64_t lo,
                           int64_t hi) {
  auto v = table.integer(row, column);
  if (!v || *v < lo || *v > hi)
    return column_error(table, row, column, fmt::format("an integer in [{}, {}]", lo, hi));
  return *v;
}

}  // namespace

Result<std::vector<Order>> read_orders_csv(const std::string& path, const Warehouse& warehouse) {
  auto table = read_csv_file(path, "order_id,release_s,sku,quantity[,function,priority,due_s]");
  if (!table) return table.error();
  auto c_order = table->column("order_id");
  auto c_release = table->column("release_s");
  auto c_sku = table->column("sku");
  auto c_qty = table->column("quantity");
  for (const auto* c : {&c_order, &c_release, &c_sku, &c_qty})
    if (!c->ok()) return c->error();
  const auto c_function = table->find_column("function");
  const auto c_priority = table->find_column("priority");
  const auto c_due = table->find_column("due_s");

  std::vector<Order> orders;
  std::unordered_map<std::string, size_t> by_external;
  for (const CsvRow& row : table->rows) {
    const std::string& external = row.fields[*c_order];
    if (external.empty() || external.size() > kMaxOrderIdLength)
      return column_error(*table, row, *c_order,
                          fmt::format("a non-empty id of at most {} bytes", kMaxOrderIdLength));
    auto release = number_in(*table, row, *c_release, 0, kMaxOrderTimeS, "seconds");
    if (!release) return release.error();
    const std::string& sku = row.fields[*c_sku];
    if (!warehouse.slotting.sku_index(sku))
      return column_error(*table, row, *c_sku, "a SKU of the slotting table");
    auto qty = integer_in(*table, row, *c_qty, 1, kMaxLineQuantity);
    if (!qty) return qty.error();
    OrderLine line{sku, *qty, LineFunction::kPick};
    if (c_function) {
      auto f = parse_line_function(row.fields[*c_function]);
      if (!f) return column_error(*table, row, *c_function, "one of pick, place, maintenance");
      line.function = *f;
    }
    // Every row's priority and due time are checked; an order takes those of
    // its first row (WMS exports repeat them per line, not always equal).
    int priority = 0;
    if (c_priority && !row.fields[*c_priority].empty()) {
      auto p = integer_in(*table, row, *c_priority, -kMaxOrderPriority, kMaxOrderPriority);
      if (!p) return p.error();
      priority = static_cast<int>(*p);
    }
    Millis due{0};
    if (c_due && !row.fields[*c_due].empty()) {
      auto d = number_in(*table, row, *c_due, 0, kMaxOrderTimeS, "seconds");
      if (!d) return d.error();
      // 0 keeps its meaning "no due time"; any other due time before the
      // release is a data error, not an order that is late from birth.
      if (*d != 0 && *d < *release)
        return column_error(
            *table, row, *c_due,
            fmt::format("0 (none) or seconds in [release_s = {}, {}]", *release, kMaxOrderTimeS));
      due = from_seconds(*d);
    }
    auto [it, inserted] = by_external.try_emplace(external, orders.size());
    if (inserted) {
      Order order;
      order.external_id = external;
      order.release = from_seconds(*release);
      order.priority = priority;
      order.due = due;
      orders.push_back(std::move(order));
    } else if (orders[it->second].release != from_seconds(*release)) {
      return Error{fmt::format("{}:{}: order '{}' has lines with different release_s", path,
                               row.line, external)};
    }
    orders[it->second].lines.push_back(std::move(line));
  }
  std::stable_sort(orders.begin(), orders.end(),
                   [](const Order& a, const Order& b) { return a.release < b.release; });
  for (size_t i = 0; i < orders.size(); ++i) orders[i].id = OrderId{static_cast<uint32_t>(i)};
  return orders;
}

}  // namespace fleetpick
