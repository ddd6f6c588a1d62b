#include "fleetpick/warehouse/render.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fleetpick/warehouse/generator.h"

namespace fleetpick {
namespace {

using ::testing::HasSubstr;

size_t count(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

TEST(RenderSvg, DrawsEveryElementOfTheLayout) {
  LayoutParams p;
  p.aisles = 4;
  p.bays_per_side = 6;
  p.middle_cross_aisles = 1;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok());
  w->walls.push_back(Rect{0, 69, 1, 70});
  const std::string svg = render_svg(*w, {});
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_EQ(count(svg, "<svg"), 1u);
  EXPECT_EQ(count(svg, "</svg>"), 1u);
  // Legend samples use the same classes, so each kind appears once more.
  EXPECT_EQ(count(svg, "class=\"shelf\""), w->shelves.size() + 1);
  EXPECT_EQ(count(svg, "class=\"aisle\""), w->aisles.size() + 1);
  EXPECT_EQ(count(svg, "class=\"aisle-label\""), w->aisles.size());
  EXPECT_EQ(count(svg, "class=\"fiducial\""), w->fiducials.size() + 1);
  EXPECT_EQ(count(svg, "class=\"station induction\""), 1u + 1);
  EXPECT_EQ(count(svg, "class=\"station packing\""), 1u + 1);
  EXPECT_EQ(count(svg, "class=\"station charging\""), 4u + 1);
  EXPECT_EQ(count(svg, "class=\"wall\""), 1u + 1);
  EXPECT_EQ(count(svg, "class=\"obstacle\""), w->obstacles.size() + 1);
  EXPECT_EQ(count(svg, "class=\"scale-bar\""), 1u);
  EXPECT_THAT(svg, HasSubstr(">packing-1</text>"));
  EXPECT_THAT(svg, HasSubstr(">default</text>"));
  EXPECT_THAT(svg, HasSubstr(" m</text></g>"));
  // Every opened group is closed.
  EXPECT_EQ(count(svg, "<g "), count(svg, "</g>"));
}

TEST(RenderSvg, FrontIsAtTheBottom) {
  LayoutParams p;
  p.aisles = 1;
  p.bays_per_side = 2;
  p.chargers = 1;
  auto w = generate_layout(p);
  ASSERT_TRUE(w.ok());
  RenderOptions o;
  o.pixels_per_metre = 10;
  o.show_fiducials = false;
  const std::string svg = render_svg(*w, o);
  EXPECT_EQ(count(svg, "class=\"fiducial\""), 1u);  // the legend sample only
  // Height 8 + 3 + 2.8 + 3 = 16.8 m; the top margin is 56 px, so the single
  // shelf's top edge (y = 13.8 m) is drawn at 56 + (16.8 - 13.8) * 10 = 86 px.
  EXPECT_THAT(svg, HasSubstr("<rect class=\"shelf\" x=\"30.00\" y=\"86.00\" width=\"10.00\" "
                             "height=\"28.00\"/>"));
}

TEST(RenderSvg, RasterRunsAreMergedAndNamesEscaped) {
  Warehouse w;
  w.name = "a<b & c";
  RasterMap m;
  m.resolution = 1;
  m.width = 4;
  m.height = 3;
  // An occupied 2 x 3 block (merged into one rect) and one unknown pixel.
  m.cells = {100, 100, 0, -1, 100, 100, 0, 0, 100, 100, 0, 0};
  w.raster = m;
  w.bounds = Rect{0, 0, 4, 3};
  RenderOptions o;
  o.pixels_per_metre = 10;
  const std::string svg = render_svg(w, o);
  EXPECT_EQ(count(svg, "class=\"occupied\""), 1u + 1);
  EXPECT_EQ(count(svg, "class=\"unknown\""), 1u + 1);
  EXPECT_THAT(svg, HasSubstr("a&lt;b &amp; c"));
  EXPECT_THAT(svg, HasSubstr("<rect class=\"occupied\" x=\"30.00\" y=\"56.00\" width=\"20.00\" "
                             "height=\"30.00\"/>"));
}

}  // namespace
}  // namespace fleetpick
