// `fleetpick layout`: generate, validate, show, export and render layouts.
// Parses options, calls the warehouse and routing modules, prints results.
// Exit codes: 0 ok, 1 invalid input (load or validation errors, write
// failures), 2 usage (contradictory or malformed options). Errors go to stderr.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>

#include "commands.h"
#include "fleetpick/core/csv.h"
#include "fleetpick/routing/routing.h"
#include "fleetpick/sim/scenario.h"
#include "fleetpick/sim/scenario_schema.h"
#include "fleetpick/warehouse/generator.h"
#include "fleetpick/warehouse/layout_io.h"
#include "fleetpick/warehouse/render.h"
#include "fleetpick/warehouse/ros_map.h"
#include "fleetpick/warehouse/summary.h"
#include "fleetpick/warehouse/tables.h"
#include "fleetpick/warehouse/validate.h"
#include "output_paths.h"

namespace fleetpick::cli {
namespace {

constexpr int kOk = 0;
constexpr int kInvalidInput = 1;
constexpr int kUsage = 2;
// layout render --scale bounds, pixels per metre.
constexpr double kMinScale = 0.1;
constexpr double kMaxScale = 1000;

// Where a layout comes from: a layout folder/YAML, a ROS map with tables, or
// (neither given) the embedded default layout.
struct SourceOptions {
  std::string path;
  std::string ros_map, fiducials, bins, stations, slotting;
  bool force = false;  // outputs may overwrite the source's files
};

// The files a source reads (none for the embedded default).
InputFiles source_inputs(const SourceOptions& o) {
  InputFiles inputs;
  if (!o.path.empty()) add_layout_inputs(o.path, "the layout", inputs);
  if (!o.ros_map.empty()) add_ros_map_inputs(o.ros_map, "the ROS map (--ros-map)", inputs);
  for (auto [flag, value] :
       {std::pair{"--fiducials", &o.fiducials}, std::pair{"--bins", &o.bins},
        std::pair{"--stations", &o.stations}, std::pair{"--slotting", &o.slotting}}) {
    if (!value->empty()) inputs.push_back({fmt::format("the table {}", flag), *value});
  }
  return inputs;
}

void print_error(std::string_view message);

// Output checks made before anything is written; prints the error.
bool outputs_ok(const Status& status) {
  if (status) return true;
  print_error(status.error().message);
  return false;
}

void add_source_options(CLI::App* cmd, SourceOptions& o) {
  cmd->add_option("path", o.path,
                  "Layout folder or layout.yaml (default: the embedded default layout)");
  cmd->add_option("--ros-map", o.ros_map,
                  "ROS map_server YAML (with --fiducials, --bins, --stations)");
  cmd->add_option("--fiducials", o.fiducials, "fiducials.csv for --ros-map");
  cmd->add_option("--bins", o.bins, "bins.csv for --ros-map");
  cmd->add_option("--stations", o.stations, "stations.csv for --ros-map");
  cmd->add_option("--slotting", o.slotting, "slotting.csv for --ros-map (optional)");
}

// Every line of an error message gets the "error: " prefix (validation reports
// one problem per line).
void print_error(std::string_view message) {
  size_t start = 0;
  while (start <= message.size()) {
    size_t end = message.find('\n', start);
    if (end == std::string_view::npos) end = message.size();
    std::cerr << "error: " << message.substr(start, end - start) << "\n";
    start = end + 1;
  }
}

struct Loaded {
  Warehouse warehouse;
  std::string source;  // for messages
};

// Loads the warehouse; on failure prints the error and stores the exit code.
std::optional<Loaded> load_source(const SourceOptions& o, int& code) {
  const bool ros = !o.ros_map.empty();
  if (ros && !o.path.empty()) {
    std::cerr << "error: give either a layout PATH or --ros-map, not both\n";
    code = kUsage;
    return std::nullopt;
  }
  if (!ros &&
      (!o.fiducials.empty() || !o.bins.empty() || !o.stations.empty() || !o.slotting.empty())) {
    std::cerr << "error: --fiducials, --bins, --stations and --slotting go with --ros-map\n";
    code = kUsage;
    return std::nullopt;
  }
  if (ros) {
    for (auto [flag, value] : {std::pair{"--fiducials", &o.fiducials}, std::pair{"--bins", &o.bins},
                               std::pair{"--stations", &o.stations}}) {
      if (value->empty()) {
        std::cerr << fmt::format("error: --ros-map needs {} too\n", flag);
        code = kUsage;
        return std::nullopt;
      }
    }
    RosMapSources src{o.ros_map, o.fiducials, o.bins, o.stations, std::nullopt};
    if (!o.slotting.empty()) src.slotting = o.slotting;
    auto w = import_ros_map(src);
    if (!w) {
      print_error(w.error().message);
      code = kInvalidInput;
      return std::nullopt;
    }
    return Loaded{std::move(*w), o.ros_map};
  }
  if (o.path.empty()) {
    auto w = default_warehouse();
    if (!w) {
      print_error("default layout: " + w.error().message);
      code = kInvalidInput;
      return std::nullopt;
    }
    return Loaded{std::move(*w), "default layout"};
  }
  auto w = load_layout(o.path);
  if (!w) {
    print_error(w.error().message);
    code = kInvalidInput;
    return std::nullopt;
  }
  return Loaded{std::move(*w), o.path};
}

// "X,Y" in metres.
std::optional<Point2> parse_point(const std::string& text) {
  const auto comma = text.find(',');
  if (comma == std::string::npos) return std::nullopt;
  double v[2];
  const std::string parts[2] = {text.substr(0, comma), text.substr(comma + 1)};
  for (int i = 0; i < 2; ++i) {
    const std::string& s = parts[i];
    auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v[i]);
    if (s.empty() || ec != std::errc{} || ptr != s.data() + s.size()) return std::nullopt;
  }
  return Point2{v[0], v[1]};
}

struct GenerateOptions {
  LayoutParams layout;
  SlottingParams slotting;
  size_t skus = 0;
  std::string popularity = "zipf";
  bool random_slotting = false;
  std::string induction_at, packing_at, charging_at;
  std::string out;
};

// The flags are the scenario's layout.generate keys: the same ranges and
// cross-checks (the schema's), with the flag named in the message
// ("--aisle-width: expected a distance in 0.5..50 m, got ...").
Status check_generate_flags(const LayoutParams& layout) {
  constexpr std::string_view kPrefix = "layout.generate.";
  const auto flag_of = [&](std::string message) {
    const size_t at = message.find(kPrefix);
    if (at == std::string::npos) return message;
    size_t end = at + kPrefix.size();
    while (end < message.size() &&
           (std::islower(static_cast<unsigned char>(message[end])) || message[end] == '_'))
      ++end;
    std::string flag = "--" + message.substr(at + kPrefix.size(), end - at - kPrefix.size());
    std::replace(flag.begin(), flag.end(), '_', '-');
    return message.substr(0, at) + flag + message.substr(end);
  };
  sim::Scenario scenario = sim::default_scenario();
  scenario.layout.source = LayoutSource::kGenerate;
  scenario.layout.generate = layout;
  sim::ReadContext context;
  context.source = "layout generate";
  context.has_marks = false;
  for (const sim::KeyDef& def : sim::scenario_schema()) {
    if (!def.path.starts_with(kPrefix)) continue;
    if (auto st = def.read(context, def.write(scenario), scenario); !st)
      return Error{flag_of(st.error().message)};
  }
  if (auto st = sim::validate_scenario(scenario); !st) return Error{flag_of(st.error().message)};
  return {};
}

int run_generate(GenerateOptions& o) {
  for (auto [flag, text, slot] :
       {std::tuple{"--induction-at", &o.induction_at, &o.layout.induction_at},
        std::tuple{"--packing-at", &o.packing_at, &o.layout.packing_at},
        std::tuple{"--charging-at", &o.charging_at, &o.layout.charging_at}}) {
    if (text->empty()) continue;
    auto p = parse_point(*text);
    if (!p) {
      std::cerr << fmt::format("error: {}: expected X,Y in metres (e.g. 30,4), got '{}'\n", flag,
                               *text);
      return kUsage;
    }
    *slot = *p;
  }
  auto model = parse_popularity_model(o.popularity);
  if (!model) {
    std::cerr << "error: --popularity: " << model.error().message << "\n";
    return kUsage;
  }
  o.slotting.popularity = *model;
  if (o.skus > 0) o.slotting.sku_count = o.skus;
  o.slotting.fast_movers_near_front = !o.random_slotting;

  if (auto st = check_generate_flags(o.layout); !st) {
    print_error(st.error().message);
    return kInvalidInput;
  }
  if (!outputs_ok(check_output_folder("--out", o.out))) return kInvalidInput;
  auto w = generate_layout(o.layout);
  if (!w) {
    print_error(w.error().message);
    return kInvalidInput;
  }
  if (auto s = generate_slotting(*w, o.slotting); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  if (auto s = save_layout(*w, o.out); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  const LayoutSummary sum = summarize(*w);
  std::cout << fmt::format(
      "wrote {}: layout.yaml, fiducials.csv, bins.csv, slotting.csv ({} aisles, {} bay faces, {} "
      "bins, {} SKUs, {} stations)\n",
      o.out, sum.aisles, sum.bay_faces, sum.bins, sum.skus, w->stations.size());
  return kOk;
}

int run_validate(const SourceOptions& src, double resolution) {
  int code = kOk;
  auto loaded = load_source(src, code);
  if (!loaded) return code;
  const Warehouse& w = loaded->warehouse;
  if (auto s = validate_geometry(w, loaded->source); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  if (auto s = check_grid_size(w.bounds, resolution, loaded->source); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  const OccupancyGrid grid = OccupancyGrid::from_warehouse(w, resolution);
  if (auto s = validate_reachability(w, grid, loaded->source); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  std::cout << fmt::format(
      "ok: {}: {} fiducials, {} bins, {} stations; every fiducial is in free space and reachable "
      "from the induction and packing stations (grid {} m)\n",
      loaded->source, w.fiducials.size(), w.bins.size(), w.stations.size(), resolution);
  return kOk;
}

int run_show(const SourceOptions& src) {
  int code = kOk;
  auto loaded = load_source(src, code);
  if (!loaded) return code;
  const Warehouse& w = loaded->warehouse;
  std::cout << format_summary(summarize(w));
  for (const Station& s : w.stations) {
    auto pose = w.fiducials.pose(s.fiducial);
    std::cout << fmt::format("  {:<18} {:<9} fiducial {:<6} {}\n", s.name, to_string(s.kind),
                             s.fiducial.value,
                             pose ? fmt::format("({:.2f}, {:.2f})", pose->x, pose->y)
                                  : std::string("(unknown fiducial)"));
  }
  return kOk;
}

int run_export(const SourceOptions& src, const std::string& out) {
  int code = kOk;
  auto loaded = load_source(src, code);
  if (!loaded) return code;
  if (!outputs_ok(check_output_folder("--out", out))) return kInvalidInput;
  if (!src.force) {
    const InputFiles inputs = source_inputs(src);
    for (const char* name : {"fiducials.csv", "bins.csv", "stations.csv", "slotting.csv"}) {
      const std::string file = (std::filesystem::path(out) / name).string();
      if (!outputs_ok(check_not_an_input("--out " + out, file, inputs))) return kInvalidInput;
    }
  }
  if (auto s = export_tables(loaded->warehouse, out); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  std::cout << fmt::format("wrote {}: fiducials.csv, bins.csv, stations.csv, slotting.csv\n", out);
  return kOk;
}

int run_render(const SourceOptions& src, const RenderOptions& options, const std::string& out) {
  int code = kOk;
  auto loaded = load_source(src, code);
  if (!loaded) return code;
  if (!outputs_ok(check_output_file("--out", out))) return kInvalidInput;
  if (!src.force && !outputs_ok(check_not_an_input("--out", out, source_inputs(src))))
    return kInvalidInput;
  const std::string svg = render_svg(loaded->warehouse, options);
  if (auto s = write_text_file(out, svg); !s) {
    print_error(s.error().message);
    return kInvalidInput;
  }
  std::cout << fmt::format("wrote {} ({} bytes)\n", out, svg.size());
  return kOk;
}

}  // namespace

void add_layout_command(CLI::App& app, ExitCode& exit_code) {
  auto* layout = app.add_subcommand(
      "layout",
      "Generate, validate, show, export and render layouts (no subcommand: show the "
      "default layout)");
  layout->require_subcommand(0, 1);
  layout->callback([layout, &exit_code] {
    if (layout->get_subcommands().empty()) exit_code.value = run_show(SourceOptions{});
  });

  // Option values live in shared_ptrs because CLI11 binds options by
  // reference and keeps copies of the callbacks; both must see one object.

  // generate
  auto gen = std::make_shared<GenerateOptions>();
  auto* g = layout->add_subcommand("generate", "Generate a parametric layout folder (YAML + CSV)");
  LayoutParams& lp = gen->layout;
  g->add_option("--out", gen->out, "Output folder")->required();
  g->add_option("--name", lp.name, "Layout name")->capture_default_str();
  g->add_option("--aisles", lp.aisles, "Number of aisles (1-99)")->capture_default_str();
  g->add_option("--bays-per-side", lp.bays_per_side, "Bays per aisle side (1-499)")
      ->capture_default_str();
  g->add_option("--bay-width", lp.bay_width_m, "Bay width, m")->capture_default_str();
  g->add_option("--shelf-depth", lp.shelf_depth_m, "Shelf depth, m (double shelves: 2x)")
      ->capture_default_str();
  g->add_option("--aisle-width", lp.aisle_width_m, "Aisle width, m")->capture_default_str();
  g->add_option("--front-cross-aisle", lp.front_cross_aisle_m, "Front cross aisle width, m")
      ->capture_default_str();
  g->add_option("--back-cross-aisle", lp.back_cross_aisle_m, "Back cross aisle width, m")
      ->capture_default_str();
  g->add_option("--middle-cross-aisles", lp.middle_cross_aisles, "Number of middle cross aisles")
      ->capture_default_str();
  g->add_option("--middle-cross-aisle-width", lp.middle_cross_aisle_m,
                "Middle cross aisle width, m")
      ->capture_default_str();
  g->add_option("--bins-per-face", lp.bins_per_face, "Bins per bay face (1-26, letters A..)")
      ->capture_default_str();
  g->add_option("--fiducial-offset", lp.fiducial_offset_m,
                "Fiducials from the shelf face into the aisle, m (less than half the aisle width)")
      ->capture_default_str();
  g->add_option("--station-zone-depth", lp.station_zone_depth_m,
                "Depth of the station zone in front, m")
      ->capture_default_str();
  g->add_option("--induction-stations", lp.induction_stations, "Number of induction stations")
      ->capture_default_str();
  g->add_option("--packing-stations", lp.packing_stations, "Number of packing stations")
      ->capture_default_str();
  g->add_option("--chargers", lp.chargers, "Number of chargers")->capture_default_str();
  g->add_option("--induction-at", gen->induction_at, "First induction station at X,Y (m)");
  g->add_option("--packing-at", gen->packing_at, "First packing station at X,Y (m)");
  g->add_option("--charging-at", gen->charging_at, "First charger at X,Y (m)");
  g->add_option("--skus", gen->skus, "Number of SKUs (default: 80% of the bins)");
  g->add_option("--popularity", gen->popularity, "SKU popularity: zipf or abc")
      ->capture_default_str();
  g->add_option("--zipf-exponent", gen->slotting.zipf_exponent, "Zipf exponent s")
      ->capture_default_str();
  g->add_flag("--random-slotting", gen->random_slotting,
              "Place SKUs at random (seeded) instead of fast movers near the packing station");
  g->add_option("--seed", gen->slotting.seed, "Seed for random slotting and quantities")
      ->capture_default_str();
  g->callback([gen, &exit_code] { exit_code.value = run_generate(*gen); });

  // validate
  auto vsrc = std::make_shared<SourceOptions>();
  auto resolution = std::make_shared<double>(0.5);
  auto* v = layout->add_subcommand("validate", "Check a layout: geometry, tables and reachability");
  add_source_options(v, *vsrc);
  v->add_option("--resolution", *resolution, "Occupancy grid resolution, m")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  v->callback(
      [vsrc, resolution, &exit_code] { exit_code.value = run_validate(*vsrc, *resolution); });

  // show
  auto ssrc = std::make_shared<SourceOptions>();
  auto* s =
      layout->add_subcommand("show", "Summarise a layout (default: the embedded default layout)");
  add_source_options(s, *ssrc);
  s->callback([ssrc, &exit_code] { exit_code.value = run_show(*ssrc); });

  // export
  auto esrc = std::make_shared<SourceOptions>();
  auto eout = std::make_shared<std::string>();
  auto* e = layout->add_subcommand("export",
                                   "Write the fiducial, bin, station and slotting tables as CSV");
  add_source_options(e, *esrc);
  e->add_option("--out", *eout, "Output folder")->required();
  e->add_flag("--force", esrc->force, "Allow the tables to overwrite the source's files");
  e->callback([esrc, eout, &exit_code] { exit_code.value = run_export(*esrc, *eout); });

  // render
  auto rsrc = std::make_shared<SourceOptions>();
  auto ropt = std::make_shared<RenderOptions>();
  auto rout = std::make_shared<std::string>();
  auto no_fiducials = std::make_shared<bool>(false);
  auto* r = layout->add_subcommand("render", "Draw a layout as SVG");
  add_source_options(r, *rsrc);
  r->add_option("--out", *rout, "Output SVG file")->required();
  r->add_flag("--force", rsrc->force, "Allow the SVG to overwrite one of the source's files");
  r->add_option("--scale", ropt->pixels_per_metre, "Pixels per metre (default: fit ~1200 px)");
  r->add_option("--title", ropt->title, "Title (default: the layout name)");
  r->add_flag("--no-fiducials", *no_fiducials, "Do not draw fiducial dots");
  r->callback([r, rsrc, ropt, rout, no_fiducials, &exit_code] {
    // 0.1 px/m draws a 1 km site 100 px wide; 1000 px/m is a pixel per
    // millimetre. Past either the drawing is useless (or, at 1e9, an SVG
    // 10^11 px wide).
    if (r->count("--scale") > 0 &&
        !(ropt->pixels_per_metre >= kMinScale && ropt->pixels_per_metre <= kMaxScale)) {
      std::cerr << fmt::format(
          "error: --scale {}: expected pixels per metre in {}..{} (leave it out to fit ~1200 px)\n",
          r->get_option("--scale")->results().back(), kMinScale, kMaxScale);
      exit_code.value = kUsage;
      return;
    }
    RenderOptions o = *ropt;
    o.show_fiducials = !*no_fiducials;
    exit_code.value = run_render(*rsrc, o, *rout);
  });
}

}  // namespace fleetpick::cli
