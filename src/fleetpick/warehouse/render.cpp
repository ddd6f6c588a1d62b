#include "fleetpick/warehouse/render.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "fleetpick/core/text.h"
#include "fleetpick/warehouse/summary.h"

namespace fleetpick {

namespace {

// World (metres) to SVG pixels; y flipped.
struct View {
  Rect world;
  double scale = 10;  // px per metre
  double left = 0, top = 0;
  double x(double wx) const { return left + (wx - world.min_x) * scale; }
  double y(double wy) const { return top + (world.max_y - wy) * scale; }
  double len(double m) const { return m * scale; }
};

void rect_el(std::string& out, const View& v, const Rect& r, std::string_view cls) {
  fmt::format_to(
      std::back_inserter(out),
      "<rect class=\"{}\" x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\"/>\n", cls,
      v.x(r.min_x), v.y(r.max_y), v.len(r.width()), v.len(r.height()));
}

// A "nice" scale bar length (1, 2 or 5 x 10^k metres) close to target.
double nice_length(double target) {
  if (!(target > 0)) return 1;
  const double p = std::pow(10.0, std::floor(std::log10(target)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= target) return m * p;
  return p;
}

std::string station_symbol(StationKind kind, double cx, double cy, double r) {
  switch (kind) {
    case StationKind::kInduction:
      return fmt::format("<rect x=\"{:.2f}\" y=\"{:.2f}\" width=\"{:.2f}\" height=\"{:.2f}\"/>",
                         cx - r, cy - r, 2 * r, 2 * r);
    case StationKind::kPacking:
      return fmt::format(
          "<polygon points=\"{:.2f},{:.2f} {:.2f},{:.2f} {:.2f},{:.2f} {:.2f},{:.2f}\"/>", cx,
          cy - r * 1.3, cx + r * 1.3, cy, cx, cy + r * 1.3, cx - r * 1.3, cy);
    case StationKind::kCharging:
      return fmt::format("<polygon points=\"{:.2f},{:.2f} {:.2f},{:.2f} {:.2f},{:.2f}\"/>", cx,
                         cy - r * 1.2, cx + r * 1.1, cy + r * 0.8, cx - r * 1.1, cy + r * 0.8);
  }
  return {};
}

// The raster as rectangles: pixels are grouped into display blocks of at
// least ~1.5 px, runs along a row are merged, then identical runs in
// consecutive rows.
void raster_rects(std::string& out, const View& v, const RasterMap& m) {
  const int k = std::max(1, static_cast<int>(std::ceil(1.5 / (m.resolution * v.scale))));
  const int bw = (m.width + k - 1) / k, bh = (m.height + k - 1) / k;
  // 0 free, 1 unknown, 2 occupied: a block is its "worst" pixel.
  std::vector<uint8_t> block(static_cast<size_t>(bw) * bh, 0);
  for (int row = 0; row < m.height; ++row)
    for (int col = 0; col < m.width; ++col) {
      const int8_t c = m.at(col, row);
      const uint8_t val = c == 0 ? 0 : c == -1 ? 1 : 2;
      uint8_t& b = block[static_cast<size_t>(row / k) * bw + col / k];
      b = std::max(b, val);
    }
  struct Open {
    int row0, rows;
  };
  std::map<std::tuple<int, int, uint8_t>, Open> open;  // (col0, col1, kind) -> rows so far
  const auto emit = [&](int c0, int c1, uint8_t kind, Open o) {
    const double bs = k * m.resolution;
    Rect r{m.origin.x + c0 * bs, m.origin.y + o.row0 * bs,
           std::min(m.origin.x + c1 * bs, m.origin.x + m.width * m.resolution),
           std::min(m.origin.y + (o.row0 + o.rows) * bs, m.origin.y + m.height * m.resolution)};
    rect_el(out, v, r, kind == 2 ? "occupied" : "unknown");
  };
  for (int row = 0; row <= bh; ++row) {
    std::map<std::tuple<int, int, uint8_t>, Open> next;
    if (row < bh) {
      for (int c = 0; c < bw;) {
        const uint8_t kind = block[static_cast<size_t>(row) * bw + c];
        int e = c + 1;
        while (e < bw && block[static_cast<size_t>(row) * bw + e] == kind) ++e;
        if (kind != 0) {
          auto key = std::make_tuple(c, e, kind);
          auto it = open.find(key);
          if (it != open.end()) {
            next[key] = Open{it->second.row0, it->second.rows + 1};
            open.erase(it);
          } else {
            next[key] = Open{row, 1};
          }
        }
        c = e;
      }
    }
    for (const auto& [key, o] : open) emit(std::get<0>(key), std::get<1>(key), std::get<2>(key), o);
    open = std::move(next);
  }
}

}  // namespace

std::string render_svg(const Warehouse& w, const RenderOptions& opt) {
  const Rect world = w.bounds.width() > 0 && w.bounds.height() > 0 ? w.bounds : Rect{0, 0, 1, 1};
  View v;
  v.world = world;
  v.scale = opt.pixels_per_metre > 0
                ? opt.pixels_per_metre
                : std::clamp(1200.0 / std::max(world.width(), world.height()), 0.5, 80.0);
  const double margin = 30, title_h = 56, legend_h = 92;
  v.left = margin;
  v.top = title_h;
  const double map_w = v.len(world.width()), map_h = v.len(world.height());
  const double svg_w = std::max(map_w + 2 * margin, 760.0);
  const double svg_h = title_h + map_h + legend_h;
  const LayoutSummary summary = summarize(w);

  std::string out;
  out.reserve(4096 + w.fiducials.size() * 80);
  fmt::format_to(
      std::back_inserter(out),
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0:.0f}\" height=\"{1:.0f}\" "
      "viewBox=\"0 0 {0:.0f} {1:.0f}\" font-family=\"DejaVu Sans, Arial, sans-serif\">\n",
      svg_w, svg_h);
  out +=
      "<style>\n"
      ".bounds{fill:#fbfbf8;stroke:#444;stroke-width:1}\n"
      ".aisle{fill:#eef3fa;stroke:none}\n"
      ".shelf{fill:#c9a66b;stroke:#7a5c2e;stroke-width:0.6}\n"
      ".wall{fill:#333}\n"
      ".obstacle{fill:#999;stroke:#555;stroke-width:0.5}\n"
      ".occupied{fill:#222}\n"
      ".unknown{fill:#c8c8c8}\n"
      ".fiducial{fill:#d62728}\n"
      ".station.induction{fill:#2ca02c}\n"
      ".station.packing{fill:#1f77b4}\n"
      ".station.charging{fill:#ff7f0e}\n"
      ".station text{fill:#111}\n"
      ".aisle-label{fill:#1f3b63;font-weight:bold;text-anchor:middle}\n"
      "text{font-size:12px}\n"
      ".title{font-size:18px;font-weight:bold}\n"
      ".subtitle{font-size:12px;fill:#444}\n"
      "</style>\n";

  const std::string title = opt.title.empty() ? (w.name.empty() ? "warehouse" : w.name) : opt.title;
  fmt::format_to(std::back_inserter(out), "<text class=\"title\" x=\"{}\" y=\"24\">{}</text>\n",
                 margin, markup_escape(title));
  fmt::format_to(
      std::back_inserter(out),
      "<text class=\"subtitle\" x=\"{}\" y=\"42\">{:.1f} m x {:.1f} m, {} aisles, {} bay "
      "faces, {} bins, {} SKUs, {} stations; front (low y) at the bottom</text>\n",
      margin, world.width(), world.height(), summary.aisles, summary.bay_faces, summary.bins,
      summary.skus, w.stations.size());

  rect_el(out, v, world, "bounds");
  if (w.raster) {
    out += "<g class=\"raster\" shape-rendering=\"crispEdges\">\n";
    raster_rects(out, v, *w.raster);
    out += "</g>\n";
  }
  for (const Aisle& a : w.aisles) rect_el(out, v, a.corridor, "aisle");
  for (const Rect& r : w.obstacles) rect_el(out, v, r, "obstacle");
  for (const Rect& r : w.shelves) rect_el(out, v, r, "shelf");
  for (const Rect& r : w.walls) rect_el(out, v, r, "wall");

  // Aisle numbers just in front of each aisle (in the front cross aisle).
  for (const Aisle& a : w.aisles) {
    const double fs = std::clamp(v.len(a.corridor.width()) * 0.55, 6.0, 16.0);
    fmt::format_to(
        std::back_inserter(out),
        "<text class=\"aisle-label\" x=\"{:.2f}\" y=\"{:.2f}\" font-size=\"{:.1f}\">{}</text>\n",
        v.x(a.corridor.center().x), v.y(a.corridor.min_y) + fs + 2, fs, a.number);
  }

  if (opt.show_fiducials) {
    const double r = std::max(1.0, v.len(0.12));
    out += "<g class=\"fiducials\">\n";
    for (const Fiducial& f : w.fiducials.all())
      fmt::format_to(std::back_inserter(out),
                     "<circle class=\"fiducial\" cx=\"{:.2f}\" cy=\"{:.2f}\" r=\"{:.2f}\"/>\n",
                     v.x(f.pose.x), v.y(f.pose.y), r);
    out += "</g>\n";
  }

  // Station labels are placed greedily: above, below, or (for tightly packed
  // stations such as a row of chargers) vertical; a label that fits nowhere
  // is left out rather than drawn over another.
  const double sr = std::clamp(v.len(0.45), 4.0, 12.0);
  std::vector<Rect> placed;  // label boxes in SVG pixels
  const auto collides = [&](const Rect& box) {
    for (const Rect& p : placed)
      if (p.intersects(box)) return true;
    return false;
  };
  const auto place_label = [&](double cx, double cy, const std::string& text) {
    const double tw = 6.0 * static_cast<double>(text.size()), th = 10, gap = sr * 1.4 + 2;
    const std::string name = markup_escape(text);
    const Rect above{cx - tw / 2, cy - gap - th, cx + tw / 2, cy - gap};
    const Rect below{cx - tw / 2, cy + gap, cx + tw / 2, cy + gap + th};
    const Rect up{cx - th / 2, cy - gap - tw, cx + th / 2, cy - gap};
    if (!collides(above)) {
      placed.push_back(above);
      fmt::format_to(std::back_inserter(out),
                     "<text x=\"{:.2f}\" y=\"{:.2f}\" font-size=\"10\" "
                     "text-anchor=\"middle\">{}</text>",
                     cx, above.max_y - 1, name);
    } else if (!collides(below)) {
      placed.push_back(below);
      fmt::format_to(std::back_inserter(out),
                     "<text x=\"{:.2f}\" y=\"{:.2f}\" font-size=\"10\" "
                     "text-anchor=\"middle\">{}</text>",
                     cx, below.max_y - 1, name);
    } else if (!collides(up)) {
      placed.push_back(up);
      fmt::format_to(std::back_inserter(out),
                     "<text x=\"{0:.2f}\" y=\"{1:.2f}\" font-size=\"10\" "
                     "transform=\"rotate(-90 {0:.2f} {1:.2f})\">{2}</text>",
                     cx + 3.5, up.max_y, name);
    }
  };
  // A run of three or more same-kind stations in a row (a charging area) gets
  // one label, "charging-1..4", centred over the run.
  std::vector<std::pair<Point2, const Station*>> drawn;
  for (const Station& s : w.stations) {
    auto pose = w.fiducials.pose(s.fiducial);
    if (!pose) continue;  // validation reports it
    drawn.emplace_back(Point2{v.x(pose->x), v.y(pose->y)}, &s);
  }
  for (size_t i = 0; i < drawn.size();) {
    size_t j = i + 1;
    while (j < drawn.size() && drawn[j].second->kind == drawn[i].second->kind &&
           std::abs(drawn[j].first.y - drawn[j - 1].first.y) < 1 &&
           distance(drawn[j].first, drawn[j - 1].first) < 40)
      ++j;
    for (size_t k = i; k < j; ++k) {
      const auto [p, s] = drawn[k];
      fmt::format_to(std::back_inserter(out), "<g class=\"station {}\">{}</g>\n",
                     to_string(s->kind), station_symbol(s->kind, p.x, p.y, sr));
    }
    if (opt.show_station_labels) {
      if (j - i >= 3) {
        const std::string& first = drawn[i].second->name;
        const std::string& last = drawn[j - 1].second->name;
        const auto dash = first.rfind('-');
        const bool same_prefix = dash != std::string::npos && last.size() > dash &&
                                 last.compare(0, dash + 1, first, 0, dash + 1) == 0;
        const std::string label =
            fmt::format("{}..{}", first, same_prefix ? last.substr(dash + 1) : last);
        place_label((drawn[i].first.x + drawn[j - 1].first.x) / 2, drawn[i].first.y, label);
      } else {
        for (size_t k = i; k < j; ++k)
          place_label(drawn[k].first.x, drawn[k].first.y, drawn[k].second->name);
      }
    }
    i = j;
  }

  // Legend and scale bar under the map.
  const double ly = title_h + map_h + 28;
  out += "<g class=\"legend\">\n";
  double lx = margin;
  const auto item = [&](const std::string& symbol, std::string_view label) {
    out += symbol;
    fmt::format_to(std::back_inserter(out), "<text x=\"{:.1f}\" y=\"{:.1f}\">{}</text>\n", lx + 18,
                   ly + 4, label);
    lx += 24 + 7.0 * static_cast<double>(label.size());
  };
  const auto box = [&](std::string_view cls) {
    return fmt::format("<rect class=\"{}\" x=\"{:.1f}\" y=\"{:.1f}\" width=\"12\" height=\"10\"/>",
                       cls, lx, ly - 5);
  };
  item(box("shelf"), "shelf");
  item(box("aisle"), "aisle");
  item(fmt::format("<circle class=\"fiducial\" cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\"/>", lx + 6, ly),
       "fiducial");
  for (StationKind k : {StationKind::kInduction, StationKind::kPacking, StationKind::kCharging})
    item(fmt::format("<g class=\"station {}\">{}</g>", to_string(k),
                     station_symbol(k, lx + 6, ly, 5)),
         to_string(k));
  if (!w.walls.empty()) item(box("wall"), "wall");
  if (!w.obstacles.empty()) item(box("obstacle"), "obstacle");
  if (w.raster) {
    item(box("occupied"), "occupied");
    item(box("unknown"), "unknown");
  }
  out += "</g>\n";

  const double bar_m = nice_length(world.width() / 5);
  const double bx = margin, by = ly + 32, bl = v.len(bar_m);
  fmt::format_to(std::back_inserter(out),
                 "<g class=\"scale-bar\" stroke=\"#111\" stroke-width=\"2\">"
                 "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{2:.1f}\" y2=\"{1:.1f}\"/>"
                 "<line x1=\"{0:.1f}\" y1=\"{3:.1f}\" x2=\"{0:.1f}\" y2=\"{4:.1f}\"/>"
                 "<line x1=\"{2:.1f}\" y1=\"{3:.1f}\" x2=\"{2:.1f}\" y2=\"{4:.1f}\"/>"
                 "<text x=\"{5:.1f}\" y=\"{6:.1f}\" stroke=\"none\">{7} m</text></g>\n",
                 bx, by, bx + bl, by - 5, by + 5, bx + bl + 8, by + 4, bar_m);
  out += "</svg>\n";
  return out;
}

}  // namespace fleetpick
