// Tests for trg::render::render_png and render_chart_png: renders synthetic scenes and charts and
// reads the PNGs back with cairo.
#include "trg/render.hpp"
#include "trg/zones.hpp"

#include <cairo.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using trg::ElevationMap;
using trg::Graph;
using trg::NodeState;
using trg::Point2;
using trg::Point3;
using trg::render::Colour;
using trg::render::Panel;
using trg::render::PathLayer;
using trg::render::RenderOptions;
using trg::render::Series;
using trg::render::GraphDrawing;
using trg::render::render_chart_png;
using trg::render::render_png;

struct Rgb {
  int r = 0, g = 0, b = 0;
};

/// A PNG read back through cairo.
class Image {
 public:
  explicit Image(const std::string& file)
      : surface_(cairo_image_surface_create_from_png(file.c_str()), cairo_surface_destroy) {}
  bool ok() const { return cairo_surface_status(surface_.get()) == CAIRO_STATUS_SUCCESS; }
  int width() const { return cairo_image_surface_get_width(surface_.get()); }
  int height() const { return cairo_image_surface_get_height(surface_.get()); }
  Rgb at(int u, int v) const {
    cairo_surface_flush(surface_.get());
    const unsigned char* data = cairo_image_surface_get_data(surface_.get());
    const int stride = cairo_image_surface_get_stride(surface_.get());
    std::uint32_t px;
    std::memcpy(&px, data + static_cast<std::size_t>(v) * stride + 4 * static_cast<std::size_t>(u),
                sizeof px);
    return {static_cast<int>((px >> 16) & 0xFF), static_cast<int>((px >> 8) & 0xFF),
            static_cast<int>(px & 0xFF)};
  }

 private:
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface_;
};

std::string temp_file(const std::string& name) { return ::testing::TempDir() + "trg_render_" + name; }

std::string read_bytes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int spread(const Rgb& c) {
  return std::max({c.r, c.g, c.b}) - std::min({c.r, c.g, c.b});
}

// ---- the reference scene ---------------------------------------------------------------------
// 200 x 100 cells of 0.05 m: 10 m x 5 m, x in [10, 20], y in [20, 25]. Rendered at 400 px that
// is 40 px per metre, 400 x 200 pixels, 2 x 2 pixels per cell.
constexpr int kRows = 100, kCols = 200;
constexpr double kRes = 0.05, kXMin = 10.0, kYMax = 25.0, kScale = 40.0;
constexpr int kSide = 400;

// World coordinates of the centre of pixel column u / pixel row v.
double px_x(int u) { return kXMin + (u + 0.5) / kScale; }
double px_y(int v) { return kYMax - (v + 0.5) / kScale; }

// Unknown block: rows 20..39, cols 150..179 = pixels u 300..359, v 40..79.
ElevationMap reference_map() {
  ElevationMap map(kRows, kCols, kRes, kXMin, kYMax);
  for (int r = 0; r < kRows; ++r)
    for (int c = 0; c < kCols; ++c) {
      const bool hole = r >= 20 && r < 40 && c >= 150 && c < 180;
      map.at(r, c) = hole ? std::numeric_limits<float>::quiet_NaN()
                          : static_cast<float>(0.1 * c * kRes + 0.02 * r * kRes);
    }
  return map;
}

// Edges, all through pixel centres so that a 1 px line covers them fully:
//   0: w = 0.9 (fully red)  horizontal along pixel row 70, u 40..240
//   1: w = 0   (white)      vertical along pixel column 200, v 50..90, crossing edge 0
//   2: w = 0.25 (half red)  horizontal along pixel row 100, u 40..240
Graph reference_graph() {
  Graph g(kXMin, kYMax - kRows * kRes, kXMin + kCols * kRes, kYMax, 0.5);
  const auto node = [&](int u, int v) { return g.add_node({px_x(u), px_y(v), 0.0}); };
  const int a = node(40, 70), b = node(240, 70);
  const int c = node(200, 50), d = node(200, 90);
  const int e = node(40, 100), f = node(240, 100);
  g.add_edge(a, b, 5.0, 0.9);
  g.add_edge(c, d, 1.0, 0.0);  // added after the red edge, yet must be drawn under it
  g.add_edge(e, f, 5.0, 0.25);
  return g;
}

// A 3 px green path along the pixel boundary y = 22 m (v = 120), covering rows 119 and 120.
std::vector<PathLayer> reference_paths() {
  PathLayer p;
  p.points = {{11.0, 22.0, 0.0}, {13.5, 22.0, 0.0}, {16.0, 22.0, 0.0}, {18.0, 21.5, 0.0}};
  p.label = "path";
  return {p};
}

RenderOptions reference_options() {
  RenderOptions o;
  o.max_side_px = kSide;
  o.start = Point2{11.0, 21.0};  // pixel (40, 160)
  o.goal = Point2{18.0, 21.5};   // pixel (320, 140)
  o.title = "render test";
  return o;
}

std::string render_reference(const std::string& name) {
  const ElevationMap map = reference_map();
  const Graph graph = reference_graph();
  const std::string file = temp_file(name);
  render_png(file, map, &graph, reference_paths(), reference_options());
  return file;
}

// ---- tests -----------------------------------------------------------------------------------

TEST(RenderPng, ImageSizeFollowsMaxSideAndAspect) {
  struct Case {
    int rows, cols, side;
  };
  for (const Case c : {Case{100, 200, 400}, Case{150, 40, 300}, Case{3, 7, 100}, Case{64, 64, 16}}) {
    ElevationMap map(c.rows, c.cols, 0.1, 0.0, 0.0, std::vector<float>(c.rows * c.cols, 1.0f));
    RenderOptions o;
    o.max_side_px = c.side;
    const std::string file = temp_file("size.png");
    render_png(file, map, nullptr, {}, o);
    const Image img(file);
    ASSERT_TRUE(img.ok());
    EXPECT_EQ(std::max(img.width(), img.height()), c.side) << c.rows << "x" << c.cols;
    // the short side keeps the aspect within a pixel
    EXPECT_NEAR(img.height(), static_cast<double>(img.width()) * c.rows / c.cols, 1.0)
        << c.rows << "x" << c.cols;
  }
}

TEST(RenderPng, UnknownCellsAreGreyAndDifferFromTerrain) {
  const Image img(render_reference("unknown.png"));
  ASSERT_TRUE(img.ok());
  ASSERT_EQ(img.width(), 400);
  ASSERT_EQ(img.height(), 200);
  // centre of the unknown block and the hatch around it: neutral grey
  for (int u : {320, 330, 340})
    for (int v : {50, 60, 70}) {
      const Rgb c = img.at(u, v);
      EXPECT_LE(spread(c), 6) << u << "," << v;
      EXPECT_GT(c.r, 120) << u << "," << v;
      EXPECT_LT(c.r, 235) << u << "," << v;
    }
  // terrain right below the block (same columns) and elsewhere: tinted, not grey
  const Rgb hole = img.at(330, 60);
  for (const auto& [u, v] : {std::pair{330, 100}, std::pair{150, 40}, std::pair{300, 120}}) {
    const Rgb t = img.at(u, v);
    EXPECT_GT(spread(t), 25) << u << "," << v;
    EXPECT_GT(std::abs(t.r - hole.r) + std::abs(t.g - hole.g) + std::abs(t.b - hole.b), 40);
  }
}

TEST(RenderPng, PathIsDrawnInItsColour) {
  const Image img(render_reference("path.png"));
  ASSERT_TRUE(img.ok());
  for (int u : {80, 140, 200}) {
    const Rgb c = img.at(u, 120);  // default colour (0, 0.75, 0.15) = (0, 191, 38)
    EXPECT_GT(c.g, 170) << u;
    EXPECT_LT(c.r, 40) << u;
    EXPECT_LT(c.b, 70) << u;
  }
}

TEST(RenderPng, EdgesColouredWhiteToRedByRisk) {
  const Image img(render_reference("edges.png"));
  ASSERT_TRUE(img.ok());
  const Rgb red = img.at(140, 70);  // w = 0.9 >= w_full_red
  EXPECT_GT(red.r, 230);
  EXPECT_LT(red.g, 30);
  EXPECT_LT(red.b, 30);
  const Rgb white = img.at(200, 85);  // w = 0
  EXPECT_GT(white.r, 245);
  EXPECT_GT(white.g, 245);
  EXPECT_GT(white.b, 245);
  const Rgb half = img.at(140, 100);  // w = 0.25: halfway, (255, 128, 128)
  EXPECT_GT(half.r, 245);
  EXPECT_NEAR(half.g, 128, 4);
  EXPECT_NEAR(half.b, 128, 4);
}

TEST(RenderPng, HighRiskEdgesDrawnOnTop) {
  const Image img(render_reference("order.png"));
  ASSERT_TRUE(img.ok());
  const Rgb crossing = img.at(200, 70);  // white edge (higher index) crosses the red edge
  EXPECT_GT(crossing.r, 230);
  EXPECT_LT(crossing.g, 30);
  EXPECT_LT(crossing.b, 30);
}

// in black and white, so that neither is a path colour nor a risk colour: the start a white
// disc in a black ring (radius 6 px at 400 px), the goal a black diamond
TEST(RenderPng, StartAndGoalMarkers) {
  const Image img(render_reference("markers.png"));
  ASSERT_TRUE(img.ok());
  const Rgb start = img.at(40, 160), ring = img.at(46, 160);
  EXPECT_GT(std::min({start.r, start.g, start.b}), 240);
  EXPECT_LT(std::max({ring.r, ring.g, ring.b}), 60);
  for (const Point2 d : {Point2{0, 0}, Point2{4, 0}, Point2{0, -4}}) {
    const Rgb goal = img.at(320 + static_cast<int>(d.x), 140 + static_cast<int>(d.y));
    EXPECT_LT(std::max({goal.r, goal.g, goal.b}), 30) << d.x << "," << d.y;
  }
  EXPECT_GT(spread(img.at(320 + 9, 140 - 9)), 25) << "terrain off the diamond's corner";
}

// the legend lists the path, then the start and goal with their markers (top-left box: rows
// of 14.6 px from v = 10.5); the risk bar spans w in [0, 1] and turns fully red at w_full_red
TEST(RenderPng, LegendHoldsStartAndGoalAndTheRiskBarGoesToOne) {
  const Image img(render_reference("legend.png"));
  ASSERT_TRUE(img.ok());
  const double row = 1.5 * 13.0 * 0.75, y0 = 6.0 + 4.5 + 0.5 * row, swatch_u = 6.0 + 4.5 + 9.0;
  const Rgb path_swatch = img.at(static_cast<int>(swatch_u), static_cast<int>(y0));
  EXPECT_GT(path_swatch.g, 150);
  EXPECT_LT(path_swatch.r, 60);
  const Rgb start_centre = img.at(static_cast<int>(swatch_u), static_cast<int>(y0 + row));
  const Rgb goal_centre = img.at(static_cast<int>(swatch_u), static_cast<int>(y0 + 2 * row));
  EXPECT_GT(std::min({start_centre.r, start_centre.g, start_centre.b}), 200);
  EXPECT_LT(std::max({goal_centre.r, goal_centre.g, goal_centre.b}), 40);
  // without a start and goal the legend has one row: the same pixel is the box's white
  RenderOptions o = reference_options();
  o.start.reset();
  o.goal.reset();
  const std::string file = temp_file("legend_none.png");
  render_png(file, reference_map(), nullptr, reference_paths(), o);
  const Image none(file);
  const Rgb empty = none.at(static_cast<int>(swatch_u), static_cast<int>(y0 + 2 * row));
  EXPECT_FALSE(std::max({empty.r, empty.g, empty.b}) < 40) << "a goal marker without a goal";

  // the risk bar (ui = 0.75): a box 7.5 px from the bottom-right corner, the bar 120 px wide with
  // 4.5 + 10.8 px on each side; with w_full_red = 0.5 the bar is red from its middle to its right
  // end (w = 1), pink at w = 0.1
  const double font = 9.0, bar_w = 120.0, box_w = bar_w + 2.0 * (4.5 + 1.2 * font);
  const double x0 = 400 - 7.5 - box_w + 4.5 + 1.2 * font;
  const double box_h = 2.0 * 4.5 + 1.3 * font + 7.5 + 3.0 + 1.3 * font, bar_v = 200 - 7.5 - box_h + 4.5 + 1.3 * font + 3.75;
  const Rgb mid = img.at(static_cast<int>(x0 + 0.6 * bar_w), static_cast<int>(bar_v));
  const Rgb end = img.at(static_cast<int>(x0 + 0.95 * bar_w), static_cast<int>(bar_v));
  const Rgb low = img.at(static_cast<int>(x0 + 0.1 * bar_w), static_cast<int>(bar_v));
  EXPECT_GT(mid.r, 240);
  EXPECT_LT(mid.g, 30);
  EXPECT_GT(end.r, 240);
  EXPECT_LT(end.g, 30);
  EXPECT_GT(low.g, 150) << "w = 0.1 is a fifth of the way to full red";
  EXPECT_GT(low.r, 240);
}

// axes along the bottom and left edges: ticks every 2 m (x 12, 14, 16, 18 at u = 80, 160, 240,
// 320; y 22, 24 at v = 120, 40); away from the edges the picture is the one without axes
TEST(RenderPng, AxesMarkTheMapsMetres) {
  const ElevationMap map = reference_map();
  RenderOptions o = reference_options();
  o.title.clear();
  o.start.reset();
  o.goal.reset();
  const std::string with = temp_file("axes_on.png"), without = temp_file("axes_off.png");
  render_png(with, map, nullptr, {}, o);
  o.axes = false;
  render_png(without, map, nullptr, {}, o);
  const Image a(with), b(without);
  ASSERT_TRUE(a.ok() && b.ok());
  for (const int u : {80, 160, 240, 320}) {
    const Rgb t = a.at(u, 198);
    EXPECT_LT(std::max({t.r, t.g, t.b}), 60) << "x tick at u = " << u;
    const Rgb between = a.at(u + 20, 198), plain = b.at(u + 20, 198);
    EXPECT_EQ(between.r, plain.r) << "no tick between ticks";
  }
  for (const int v : {120}) {
    const Rgb t = a.at(1, v);
    EXPECT_LT(std::max({t.r, t.g, t.b}), 60) << "y tick at v = " << v;
  }
  int differ_inside = 0, differ_band = 0;
  for (int v = 0; v < 200; ++v)
    for (int u = 0; u < 400; ++u) {
      const Rgb p = a.at(u, v), q = b.at(u, v);
      const bool same = p.r == q.r && p.g == q.g && p.b == q.b;
      // labels ("12 m" up to 30 px wide, 14 px high) and the scale bar, moved up above them
      const bool band = v >= 200 - 30 || u < 40 || (u < 110 && v >= 150);
      if (!same) (band ? differ_band : differ_inside) += 1;
    }
  EXPECT_EQ(differ_inside, 0);
  EXPECT_GT(differ_band, 200) << "tick labels drawn";
}

namespace {
/// Three nodes (valid, frontier, invalid) on the reference map, drawn with `drawing`; the picture.
Image nodes_by_state(GraphDrawing drawing, const std::string& name) {
  const ElevationMap map = reference_map();
  Graph g(kXMin, 20.0, 20.0, kYMax, 0.5);
  g.add_node({px_x(100), px_y(150), 0.0}, NodeState::Valid);
  g.add_node({px_x(150), px_y(150), 0.0}, NodeState::Frontier);
  g.add_node({px_x(200), px_y(150), 0.0}, NodeState::Invalid);
  RenderOptions o;
  o.max_side_px = kSide;
  o.draw_nodes = true;
  o.graph_drawing = drawing;
  const std::string file = temp_file(name);
  const bool as_pixels = render_png(file, map, &g, {}, o).graph_as_pixels;
  if (drawing != GraphDrawing::Automatic) EXPECT_EQ(as_pixels, drawing == GraphDrawing::Pixels);
  return Image(file);
}

/// Valid nodes blue, frontier orange, invalid black.
void expect_node_colours(const Image& img) {
  const Rgb valid = img.at(100, 150), frontier = img.at(150, 150), invalid = img.at(200, 150);
  EXPECT_GT(valid.b, valid.r + 60);
  EXPECT_LT(valid.r, 60);
  EXPECT_GT(frontier.r, 220);
  EXPECT_GT(frontier.g, 100);
  EXPECT_LT(frontier.g, 180);
  EXPECT_LT(frontier.b, 50);
  EXPECT_LT(invalid.r + invalid.g + invalid.b, 40);
}
}  // namespace

TEST(RenderPng, DrawsNodesByState) {
  const Image img = nodes_by_state(GraphDrawing::Automatic, "nodes.png");
  ASSERT_TRUE(img.ok());
  expect_node_colours(img);
}

TEST(RenderPng, HillshadeLitFromNorthWest) {
  // A valley along y (then along x): the bank facing the light (west-facing east bank, then
  // north-facing south bank) must be clearly brighter than the mirror-image bank at the same
  // heights.
  const int n = 100;
  for (const bool along_y : {true, false}) {
    ElevationMap map(n, n, 0.05, 0.0, 5.0);
    for (int r = 0; r < n; ++r)
      for (int c = 0; c < n; ++c)
        map.at(r, c) = static_cast<float>(0.5 * std::abs((along_y ? c : r) - 49.5) * 0.05);
    RenderOptions o;
    o.max_side_px = 200;  // 2 px per cell: cell 25 = pixels 50-51, cell 74 = pixels 148-149
    const std::string file = temp_file("shade.png");
    render_png(file, map, nullptr, {}, o);
    const Image img(file);
    ASSERT_TRUE(img.ok());
    const Rgb shaded = along_y ? img.at(50, 100) : img.at(100, 50);  // east- / south-facing
    const Rgb lit = along_y ? img.at(149, 100) : img.at(100, 149);   // west- / north-facing
    EXPECT_GT(lit.r + lit.g + lit.b, shaded.r + shaded.g + shaded.b + 60) << along_y;
  }
}

TEST(RenderPng, SameInputsGiveIdenticalBytes) {
  const std::string a = read_bytes(render_reference("same_a.png"));
  const std::string b = read_bytes(render_reference("same_b.png"));
  ASSERT_GT(a.size(), 100u);
  EXPECT_EQ(a, b);
}

TEST(RenderPng, NullGraphAndUnknownMap) {
  ElevationMap map(40, 80, 0.1, 0.0, 4.0);  // all unknown
  RenderOptions o;
  o.max_side_px = 160;
  const std::string file = temp_file("unknown_map.png");
  render_png(file, map, nullptr, {}, o);
  const Image img(file);
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img.width(), 160);
  EXPECT_EQ(img.height(), 80);
  EXPECT_LE(spread(img.at(80, 30)), 6);
}

TEST(RenderPng, UnwritableFileThrowsRuntimeError) {
  const ElevationMap map = reference_map();
  const std::string file = ::testing::TempDir() + "trg_no_such_dir/sub/out.png";
  try {
    render_png(file, map, nullptr, {}, reference_options());
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write PNG '" + file + "'"), std::string::npos)
        << e.what();
  }
}

TEST(RenderPng, InvalidArgumentsThrow) {
  EXPECT_THROW(render_png(temp_file("empty.png"), ElevationMap{}, nullptr, {}), std::invalid_argument);
  const ElevationMap map = reference_map();
  RenderOptions o;
  o.max_side_px = 15;
  EXPECT_THROW(render_png(temp_file("small.png"), map, nullptr, {}, o), std::invalid_argument);
  o.max_side_px = 20001;
  EXPECT_THROW(render_png(temp_file("big.png"), map, nullptr, {}, o), std::invalid_argument);
}

// ---- graphs drawn per pixel (GraphDrawing::Pixels) -------------------------------------------

using trg::render::GraphDrawing;
using trg::render::RenderInfo;

/// How far apart two pictures of the same size are: the mean absolute difference per channel
/// [0, 255] and the share of pixels where some channel differs by more than 48.
struct Difference {
  double mean = 0.0, share_far = 0.0;
};
Difference difference(const Image& a, const Image& b) {
  Difference d;
  long far = 0;
  for (int v = 0; v < a.height(); ++v)
    for (int u = 0; u < a.width(); ++u) {
      const Rgb x = a.at(u, v), y = b.at(u, v);
      const int dr = std::abs(x.r - y.r), dg = std::abs(x.g - y.g), db = std::abs(x.b - y.b);
      d.mean += dr + dg + db;
      far += std::max({dr, dg, db}) > 48;
    }
  const double n = static_cast<double>(a.width()) * a.height();
  d.mean /= 3.0 * n;
  d.share_far = far / n;
  return d;
}

TEST(RenderPng, PixelsDrawTheReferenceSceneAsLinesDo) {
  const ElevationMap map = reference_map();
  const Graph graph = reference_graph();
  RenderOptions o = reference_options();
  o.graph_drawing = GraphDrawing::Lines;
  const RenderInfo lines = render_png(temp_file("ref_lines.png"), map, &graph, reference_paths(), o);
  o.graph_drawing = GraphDrawing::Pixels;
  const RenderInfo pixels = render_png(temp_file("ref_pixels.png"), map, &graph, reference_paths(), o);
  EXPECT_FALSE(lines.graph_as_pixels);
  EXPECT_TRUE(pixels.graph_as_pixels);
  EXPECT_EQ(lines.edges_drawn, 3);
  EXPECT_EQ(pixels.edges_drawn, 3);
  const Image img(temp_file("ref_pixels.png")), ref(temp_file("ref_lines.png"));
  ASSERT_TRUE(img.ok() && ref.ok());
  // the same colours where Lines' tests look
  const Rgb red = img.at(140, 70), white = img.at(200, 85), half = img.at(140, 100), crossing = img.at(200, 70);
  EXPECT_GT(red.r, 230);
  EXPECT_LT(red.g, 30);
  EXPECT_LT(red.b, 30);
  EXPECT_GT(white.r, 245);
  EXPECT_GT(white.g, 245);
  EXPECT_GT(white.b, 245);
  EXPECT_GT(half.r, 245);
  EXPECT_NEAR(half.g, 128, 4);
  EXPECT_NEAR(half.b, 128, 4);
  EXPECT_GT(crossing.r, 230) << "the red edge must be drawn over the white one";
  EXPECT_LT(crossing.g, 30);
  // and next to the lines (their antialiased sides) about what cairo gives
  for (int v : {68, 69, 71, 72})
    for (int u : {60, 140, 230}) {
      const Rgb a = img.at(u, v), b = ref.at(u, v);
      EXPECT_LE(std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b), 3 * 40) << u << "," << v;
    }
  const Difference d = difference(img, ref);
  EXPECT_LT(d.mean, 1.0);
  EXPECT_LT(d.share_far, 0.002);
}

TEST(RenderPng, PixelsDrawNodesByState) {
  const Image img = nodes_by_state(GraphDrawing::Pixels, "nodes_pixels.png");
  ASSERT_TRUE(img.ok());
  expect_node_colours(img);
  // a disc of radius 1.5 px (at 400 px): in at 1 px from the centre, out at 4 px
  EXPECT_LT(img.at(201, 150).r + img.at(201, 150).g + img.at(201, 150).b, 40);
  EXPECT_GT(spread(img.at(204, 150)), 25) << "terrain 4 px from the node";
}

/// A big graph on a 75 m map at 0.25 m: a lattice of 245 x 245 nodes 0.3 m apart with edges to
/// the east, north, north-east and north-west neighbours (about 239,000 edges); the edges in the
/// band 20 m < x < 30 m have w = 0.9 (red), the others w = 0.02 (nearly white).
struct BigScene {
  ElevationMap map = ElevationMap(300, 300, 0.25, 0.0, 75.0, std::vector<float>(90000, 0.0f));
  Graph graph = Graph(0.0, 0.0, 75.0, 75.0, 1.0);
  BigScene() {
    for (int r = 0; r < 300; ++r)
      for (int c = 0; c < 300; ++c) map.at(r, c) = static_cast<float>(0.5 * std::sin(0.05 * c) + 0.01 * r);
    const int n = 245;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) graph.add_node({0.5 + 0.3 * i, 0.5 + 0.3 * j, 0.0});
    const auto id = [&](int i, int j) { return j * n + i; };
    const auto link = [&](int a, int b) {
      const trg::Point3 &p = graph.node(a).p, &q = graph.node(b).p;
      const double mid = 0.5 * (p.x + q.x);
      graph.add_edge(a, b, std::hypot(p.x - q.x, p.y - q.y), mid > 20.0 && mid < 30.0 ? 0.9 : 0.02);
    };
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        if (i + 1 < n) link(id(i, j), id(i + 1, j));
        if (j + 1 < n) link(id(i, j), id(i, j + 1));
        if (i + 1 < n && j + 1 < n) link(id(i, j), id(i + 1, j + 1));
        if (i > 0 && j + 1 < n) link(id(i, j), id(i - 1, j + 1));
      }
  }
  /// A path from (5, 70) to (70, 5) [m].
  std::vector<PathLayer> path() const {
    PathLayer p;
    for (int k = 0; k <= 20; ++k) p.points.push_back({5.0 + 3.25 * k, 70.0 - 3.25 * k, 0.0});
    p.label = "path";
    return {p};
  }
};

TEST(RenderPng, ABigGraphIsDrawnPerPixelLikeItsLinesAndStillShowsThePath) {
  const BigScene scene;
  ASSERT_GT(scene.graph.live_edge_count(), 200000);
  RenderOptions o;
  o.max_side_px = 600;  // 8 px per metre: edges of 2.4 and 3.4 px
  std::vector<double> progress;
  o.progress = [&](double x) { progress.push_back(x); };
  const std::string auto_file = temp_file("big_auto.png");
  const RenderInfo info = render_png(auto_file, scene.map, &scene.graph, scene.path(), o);
  EXPECT_TRUE(info.graph_as_pixels) << "over 200,000 edges are drawn per pixel";
  EXPECT_EQ(info.edges_drawn, scene.graph.live_edge_count());
  EXPECT_NEAR(info.median_edge_px, 2.4, 0.01);
  ASSERT_FALSE(progress.empty());
  EXPECT_TRUE(std::is_sorted(progress.begin(), progress.end()));
  EXPECT_EQ(progress.back(), 1.0);

  const Image img(auto_file);
  ASSERT_TRUE(img.ok());
  ASSERT_EQ(img.width(), 600);
  // the path, green, where it crosses the white part and the red band
  for (const double s : {0.15, 0.5, 0.8}) {
    const double x = 5.0 + 65.0 * s, y = 70.0 - 65.0 * s;
    const Rgb c = img.at(static_cast<int>(x * 8.0), static_cast<int>((75.0 - y) * 8.0));
    EXPECT_GT(c.g, 150) << s;
    EXPECT_LT(c.r, 60) << s;
  }
  // the carpet of edges: red in the band, nearly white beside it, terrain beyond the lattice
  const Rgb band = img.at(25 * 8, 100), plain = img.at(50 * 8, 100), beyond = img.at(596, 100);
  EXPECT_GT(band.r, 230);
  EXPECT_LT(band.g, 40);
  EXPECT_GT(plain.r + plain.g + plain.b, 3 * 235);
  EXPECT_GT(spread(beyond), 25) << "terrain outside the graph";

  // cairo's lines give the same picture
  o.graph_drawing = GraphDrawing::Lines;
  const std::string lines_file = temp_file("big_lines.png");
  EXPECT_FALSE(render_png(lines_file, scene.map, &scene.graph, scene.path(), o).graph_as_pixels);
  const Difference d = difference(img, Image(lines_file));
  EXPECT_LT(d.mean, 2.0);
  EXPECT_LT(d.share_far, 0.01);
}

TEST(RenderPng, AGraphFineOnThePictureIsDrawnPerPixelAndACoarseOneAsLines) {
  const ElevationMap map = reference_map();
  const Graph graph = reference_graph();  // edges of 1 to 5 m: 40 to 200 px at 400 px
  RenderOptions o = reference_options();
  EXPECT_FALSE(render_png(temp_file("coarse.png"), map, &graph, {}, o).graph_as_pixels);
  // a lattice 0.04 m apart (under 2 px at 40 px per metre)
  Graph fine(kXMin, 20.0, 20.0, kYMax, 0.5);
  for (int i = 0; i < 50; ++i) fine.add_node({11.0 + 0.04 * i, 22.0, 0.0});
  for (int i = 0; i + 1 < 50; ++i) fine.add_edge(i, i + 1, 0.04, 0.3);
  const RenderInfo info = render_png(temp_file("fine.png"), map, &fine, {}, o);
  EXPECT_TRUE(info.graph_as_pixels);
  EXPECT_NEAR(info.median_edge_px, 1.6, 1e-6);
  EXPECT_EQ(info.edges_drawn, 49);
}

// ---- zones (issue 16) ------------------------------------------------------------------------
// On the reference map (2 x 2 pixels per cell at 400 px): a keep-out square of cells rows
// 55..84, cols 60..99 = pixels v 110..169, u 120..199, and a white edge across it along v = 140.

using trg::ZoneKind;
using trg::ZoneMask;

constexpr int kKoV0 = 110, kKoV1 = 169, kKoU0 = 120, kKoU1 = 199;

ZoneMask keep_out_square(const ElevationMap& map) {
  ZoneMask z(map);
  for (int r = 55; r <= 84; ++r)
    for (int c = 60; c <= 99; ++c) z.mark(r, c, ZoneKind::KeepOut);
  return z;
}

Graph edge_across_the_square() {
  Graph g(kXMin, kYMax - kRows * kRes, kXMin + kCols * kRes, kYMax, 0.5);
  g.add_edge(g.add_node({px_x(100), px_y(140), 0.0}), g.add_node({px_x(220), px_y(140), 0.0}), 3.0, 0.0);
  return g;
}

RenderOptions zone_test_options(GraphDrawing drawing) {
  RenderOptions o;
  o.max_side_px = kSide;
  o.axes = false;
  o.graph_drawing = drawing;
  return o;
}

// the zone's blend of a terrain channel t at opacity a (render.cpp: dark red 0.55, 0.02, 0.02)
double blend(int t, double zone, double a) { return t + a * (zone * 255.0 - t); }
bool is_keep_out_blend(const Rgb& p, const Rgb& t, double a) {
  return std::abs(p.r - blend(t.r, 0.55, a)) <= 1.5 && std::abs(p.g - blend(t.g, 0.02, a)) <= 1.5 &&
         std::abs(p.b - blend(t.b, 0.02, a)) <= 1.5;
}

TEST(RenderZones, KeepOutCellsHaveTheZoneColourUnderTheGraphInBothDrawings) {
  const ElevationMap map = reference_map();
  const ZoneMask zones = keep_out_square(map);
  const Graph g = edge_across_the_square();
  for (const GraphDrawing drawing : {GraphDrawing::Lines, GraphDrawing::Pixels}) {
    SCOPED_TRACE(drawing == GraphDrawing::Lines ? "Lines" : "Pixels");
    RenderOptions o = zone_test_options(drawing);
    const std::string plain_file = temp_file("zones_plain.png"), zone_file = temp_file("zones_ko.png");
    render_png(plain_file, map, &g, {}, o);
    o.zones = &zones;
    const RenderInfo info = render_png(zone_file, map, &g, {}, o);
    EXPECT_EQ(info.graph_as_pixels, drawing == GraphDrawing::Pixels);
    EXPECT_EQ(info.zone_legend_rows, 1);
    const Image with(zone_file), without(plain_file);
    ASSERT_TRUE(with.ok() && without.ok());
    int tinted = 0, hatched = 0, other = 0, outside_changed = 0;
    for (int v = 0; v < 200; ++v)
      for (int u = 0; u < 400; ++u) {
        const Rgb p = with.at(u, v), t = without.at(u, v);
        const bool inside = v >= kKoV0 + 2 && v <= kKoV1 - 2 && u >= kKoU0 + 2 && u <= kKoU1 - 2;
        const bool near_edge = std::abs(v - 140) <= 2 && u >= 98 && u <= 222;
        const bool legend = u < 200 && v < 40;
        const bool in_square = v >= kKoV0 && v <= kKoV1 && u >= kKoU0 && u <= kKoU1;
        if (inside && !near_edge) {
          if (is_keep_out_blend(p, t, 0.45)) ++tinted;
          else if (is_keep_out_blend(p, t, 0.85)) ++hatched;
          else ++other;
        }
        if (!in_square && !legend && (p.r != t.r || p.g != t.g || p.b != t.b)) ++outside_changed;
      }
    EXPECT_EQ(other, 0) << "every pixel inside the square is the translucent red or its hatch";
    EXPECT_GT(tinted, 2000);
    EXPECT_GT(hatched, 500);
    EXPECT_EQ(outside_changed, 0) << "outside the square and the legend the picture is as without zones";
    // the edge stays on top of the zone, white
    const Rgb on_edge = with.at(160, 140);
    EXPECT_GT(std::min({on_edge.r, on_edge.g, on_edge.b}), 245);
    // the boundary is outlined in the dark red (0.33, 0, 0), on the zone's side
    for (const auto& [u, v] : {std::pair{150, kKoV0}, std::pair{150, kKoV1}, std::pair{kKoU0, 125}, std::pair{kKoU1, 125}}) {
      const Rgb b = with.at(u, v);
      EXPECT_NEAR(b.r, 84, 1) << u << "," << v;
      EXPECT_LE(b.g + b.b, 1) << u << "," << v;
    }
    const Rgb just_outside = with.at(150, kKoV0 - 1), plain = without.at(150, kKoV0 - 1);
    EXPECT_EQ(just_outside.r, plain.r);
    // the legend: a panel in the top-left corner (light) that is not there without zones
    int legend_changed = 0;
    for (int v = 0; v < 40; ++v)
      for (int u = 0; u < 200; ++u) {
        const Rgb p = with.at(u, v), t = without.at(u, v);
        legend_changed += (p.r != t.r || p.g != t.g || p.b != t.b);
      }
    EXPECT_GT(legend_changed, 500);
  }
}

TEST(RenderZones, NoZonesOrEmptyZonesGiveTheSameBytesAsBefore) {
  const ElevationMap map = reference_map();
  const Graph graph = reference_graph();
  for (const GraphDrawing drawing : {GraphDrawing::Lines, GraphDrawing::Pixels}) {
    RenderOptions o = reference_options();
    o.graph_drawing = drawing;
    const std::string before = temp_file("zones_none.png"), empty = temp_file("zones_empty.png");
    const RenderInfo a = render_png(before, map, &graph, reference_paths(), o);
    const ZoneMask nothing(map);
    o.zones = &nothing;
    const RenderInfo b = render_png(empty, map, &graph, reference_paths(), o);
    EXPECT_EQ(a.zone_legend_rows, 0);
    EXPECT_EQ(b.zone_legend_rows, 0);
    EXPECT_EQ(read_bytes(before), read_bytes(empty));
    // and a mask with zones does change the picture (the comparison can fail)
    const ZoneMask some = keep_out_square(map);
    o.zones = &some;
    render_png(empty, map, &graph, reference_paths(), o);
    EXPECT_NE(read_bytes(before), read_bytes(empty));
  }
}

TEST(RenderZones, OutsideTheAllowedAreaIsGreyedAndAvoidIsOrangeByFactor) {
  const ElevationMap map = reference_map();
  // allowed: the left half (cols < 100, pixels u < 200); avoid: rows 60..89, cols 20..49
  // (pixels v 120..179, u 40..99), inside the allowed area
  const auto zones_with = [&](float factor) {
    ZoneMask z(map);
    for (int r = 0; r < kRows; ++r)
      for (int c = 0; c < 100; ++c) z.mark(r, c, ZoneKind::Allowed);
    for (int r = 60; r < 90; ++r)
      for (int c = 20; c < 50; ++c) z.mark(r, c, ZoneKind::Avoid, factor);
    return z;
  };
  const ZoneMask low = zones_with(1.0f), high = zones_with(8.0f);
  RenderOptions o = zone_test_options(GraphDrawing::Automatic);
  const std::string plain_file = temp_file("zones_plain2.png"), low_file = temp_file("zones_low.png"),
                    high_file = temp_file("zones_high.png");
  render_png(plain_file, map, nullptr, {}, o);
  o.zones = &low;
  EXPECT_EQ(render_png(low_file, map, nullptr, {}, o).zone_legend_rows, 2);
  o.zones = &high;
  EXPECT_EQ(render_png(high_file, map, nullptr, {}, o).zone_legend_rows, 2);
  const Image plain(plain_file), a(low_file), b(high_file);
  ASSERT_TRUE(plain.ok() && a.ok() && b.ok());
  // outside the allowed area (the unknown block at u 300..359, v 40..79 aside): grey
  for (const auto& [u, v] : {std::pair{250, 100}, std::pair{380, 150}, std::pair{220, 190}}) {
    EXPECT_GT(spread(plain.at(u, v)), 30) << "the terrain is coloured there";
    EXPECT_LE(spread(a.at(u, v)), 1) << u << "," << v;
  }
  EXPECT_EQ(a.at(150, 100).r, plain.at(150, 100).r) << "inside the allowed area, away from the avoid zone";
  // avoid: orange over the terrain, the stronger the larger the factor
  const auto orange_shift = [&](const Image& img, int u, int v) {
    const Rgb p = img.at(u, v), t = plain.at(u, v);
    return (p.r - t.r) - (p.b - t.b);  // towards (1, 0.55, 0): red up, blue down
  };
  for (const auto& [u, v] : {std::pair{70, 150}, std::pair{50, 130}}) {
    EXPECT_GT(orange_shift(a, u, v), 20) << u << "," << v;
    EXPECT_GT(orange_shift(b, u, v), orange_shift(a, u, v) + 10) << u << "," << v;
  }
}

TEST(RenderZones, LegendRowsOnlyForTheKindsPresent) {
  const ElevationMap map = reference_map();
  RenderOptions o = zone_test_options(GraphDrawing::Automatic);
  ZoneMask avoid_only(map);
  avoid_only.mark(50, 100, ZoneKind::Avoid, 2.0f);
  ZoneMask all = keep_out_square(map);
  all.mark(50, 100, ZoneKind::Avoid, 2.0f);
  all.mark(50, 101, ZoneKind::Avoid, 5.0f);
  for (int r = 0; r < kRows; ++r)
    for (int c = 0; c < 150; ++c) all.mark(r, c, ZoneKind::Allowed);
  const std::string none_file = temp_file("zl_none.png"), one_file = temp_file("zl_one.png"), all_file = temp_file("zl_all.png");
  EXPECT_EQ(render_png(none_file, map, nullptr, {}, o).zone_legend_rows, 0);
  o.zones = &avoid_only;
  EXPECT_EQ(render_png(one_file, map, nullptr, {}, o).zone_legend_rows, 1);
  o.zones = &all;
  EXPECT_EQ(render_png(all_file, map, nullptr, {}, o).zone_legend_rows, 3);
  // the legend panel (rows of 1.5 x 13 x 0.75 px from v = 6 + 4.5): one row ends above v = 26,
  // three rows reach past v = 40; at u = 8 (inside the panel, left of the swatches) the panel is
  // near white where it is and terrain where it is not
  const Image none(none_file), one(one_file), three(all_file);
  ASSERT_TRUE(none.ok() && one.ok() && three.ok());
  const auto panel_at = [&](const Image& img, int v) {
    const Rgb p = img.at(8, v), t = none.at(8, v);
    return p.r != t.r || p.g != t.g || p.b != t.b;
  };
  EXPECT_FALSE(panel_at(none, 15));
  EXPECT_TRUE(panel_at(one, 15));
  EXPECT_FALSE(panel_at(one, 40));
  EXPECT_TRUE(panel_at(three, 15));
  EXPECT_TRUE(panel_at(three, 40));
}

TEST(RenderZones, ZonesOnAnotherGridAreRefused) {
  const ElevationMap map = reference_map();
  const ElevationMap other(50, 50, kRes, kXMin, kYMax, std::vector<float>(2500, 1.0f));
  ZoneMask z(other);
  z.mark(1, 1, ZoneKind::KeepOut);
  RenderOptions o;
  o.max_side_px = kSide;
  o.zones = &z;
  try {
    render_png(temp_file("zones_grid.png"), map, nullptr, {}, o);
    FAIL() << "a mask on another grid was drawn";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("another grid"), std::string::npos) << e.what();
  }
}

// ---- graph tiles (graph_tile_png) --------------------------------------------------------------

using trg::render::TileInfo;
using trg::render::graph_tile_png;
constexpr double kNaNForTiles = std::numeric_limits<double>::quiet_NaN();

/// A PNG from bytes, read back through cairo; at(u, v) with alpha (premultiplied, as cairo holds it).
struct Rgba {
  int r = 0, g = 0, b = 0, a = 0;
};
class Tile {
 public:
  explicit Tile(const std::string& png) : surface_(nullptr, cairo_surface_destroy) {
    struct Reader {
      const std::string* bytes;
      std::size_t at = 0;
    } reader{&png};
    surface_.reset(cairo_image_surface_create_from_png_stream(
        [](void* closure, unsigned char* data, unsigned int length) -> cairo_status_t {
          auto* r = static_cast<Reader*>(closure);
          if (r->at + length > r->bytes->size()) return CAIRO_STATUS_READ_ERROR;
          std::memcpy(data, r->bytes->data() + r->at, length);
          r->at += length;
          return CAIRO_STATUS_SUCCESS;
        },
        &reader));
  }
  bool ok() const { return cairo_surface_status(surface_.get()) == CAIRO_STATUS_SUCCESS; }
  int width() const { return cairo_image_surface_get_width(surface_.get()); }
  int height() const { return cairo_image_surface_get_height(surface_.get()); }
  Rgba at(int u, int v) const {
    cairo_surface_flush(surface_.get());
    const unsigned char* data = cairo_image_surface_get_data(surface_.get());
    const int stride = cairo_image_surface_get_stride(surface_.get());
    std::uint32_t px;
    std::memcpy(&px, data + static_cast<std::size_t>(v) * stride + 4 * static_cast<std::size_t>(u), sizeof px);
    // images without alpha come back as RGB24: opaque
    const bool alpha = cairo_image_surface_get_format(surface_.get()) == CAIRO_FORMAT_ARGB32;
    return {static_cast<int>((px >> 16) & 0xFF), static_cast<int>((px >> 8) & 0xFF), static_cast<int>(px & 0xFF),
            alpha ? static_cast<int>(px >> 24) : 255};
  }

 private:
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface_;
};

TEST(GraphTile, TheReferenceSceneAsRenderPngDrawsIt) {
  const Graph graph = reference_graph();
  const trg::Box box{kXMin, kYMax - kRows * kRes, kXMin + kCols * kRes, kYMax};  // 40 px per metre at 400 x 200
  TileInfo info;
  const Tile tile(graph_tile_png(graph, box, 400, 200, {}, &info));
  ASSERT_TRUE(tile.ok());
  ASSERT_EQ(tile.width(), 400);
  ASSERT_EQ(tile.height(), 200);
  EXPECT_EQ(info.edges_drawn, 3);
  EXPECT_EQ(info.nodes_looked, 6);
  // on the lines: opaque, the colours of render_png's picture (per pixel)
  RenderOptions o = reference_options();
  o.graph_drawing = GraphDrawing::Pixels;
  o.title.clear();
  const std::string file = temp_file("tile_ref.png");
  render_png(file, reference_map(), &graph, {}, o);
  const Image img(file);
  for (const auto& [u, v] : {std::pair{140, 70}, std::pair{200, 85}, std::pair{140, 100}, std::pair{200, 70}, std::pair{60, 70}}) {
    const Rgba t = tile.at(u, v);
    const Rgb p = img.at(u, v);
    EXPECT_EQ(t.a, 255) << u << "," << v;
    EXPECT_NEAR(t.r, p.r, 1) << u << "," << v;
    EXPECT_NEAR(t.g, p.g, 1) << u << "," << v;
    EXPECT_NEAR(t.b, p.b, 1) << u << "," << v;
  }
  EXPECT_GT(tile.at(200, 70).r, 230);
  EXPECT_LT(tile.at(200, 70).g, 30) << "riskiest on top";
  // next to the lines (1 px through pixel centres) and away from them: transparent
  EXPECT_EQ(tile.at(140, 71).a, 0);
  EXPECT_EQ(tile.at(140, 74).a, 0);
  EXPECT_EQ(tile.at(300, 150).a, 0);
  EXPECT_EQ(tile.at(5, 5).a, 0);
}

TEST(GraphTile, ATileCostsWhatItShowsAndTilesJoinWithoutSeams) {
  const BigScene scene;
  const int nodes = scene.graph.node_count();
  // a 10 m tile in the lattice: only the nodes near it (the box and 2 m around it)
  TileInfo small;
  const Tile band(graph_tile_png(scene.graph, {20.0, 40.0, 30.0, 50.0}, 256, 256, {}, &small));
  ASSERT_TRUE(band.ok());
  EXPECT_LT(small.nodes_looked, 14 * 14 / 0.09 * 1.1);
  EXPECT_GT(small.nodes_looked, 14 * 14 / 0.09 * 0.9);
  EXPECT_LT(small.nodes_looked, nodes / 20);
  const Rgba red = band.at(128, 128);
  EXPECT_EQ(red.a, 255);
  EXPECT_GT(red.r, 230);
  EXPECT_LT(red.g, 40);
  // a tile beyond the graph: nothing looked at, all transparent
  TileInfo none;
  const Tile empty(graph_tile_png(scene.graph, {100.0, 100.0, 110.0, 110.0}, 64, 64, {}, &none));
  EXPECT_EQ(none.nodes_looked, 0);
  EXPECT_EQ(none.edges_drawn, 0);
  EXPECT_EQ(empty.at(32, 32).a, 0);

  // the whole graph in one tile of 600 x 600 and in two of 300 x 600: the same pixels
  TileInfo whole_info;
  const Tile whole(graph_tile_png(scene.graph, {0.0, 0.0, 75.0, 75.0}, 600, 600, {}, &whole_info));
  const Tile west(graph_tile_png(scene.graph, {0.0, 0.0, 37.5, 75.0}, 300, 600));
  const Tile east(graph_tile_png(scene.graph, {37.5, 0.0, 75.0, 75.0}, 300, 600));
  EXPECT_EQ(whole_info.edges_drawn, scene.graph.live_edge_count());
  int worst = 0;
  for (int v = 0; v < 600; v += 3)
    for (int u = 0; u < 600; u += 1) {
      const Rgba a = whole.at(u, v), b = u < 300 ? west.at(u, v) : east.at(u - 300, v);
      worst = std::max({worst, std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b), std::abs(a.a - b.a)});
    }
  EXPECT_LE(worst, 2);
  // zoomed out, the carpet: red in the band, nearly white beside it, clear beyond the lattice
  EXPECT_GT(whole.at(25 * 8, 100).r, 230);
  EXPECT_LT(whole.at(25 * 8, 100).g, 40);
  EXPECT_GT(whole.at(50 * 8, 100).g, 235);
  EXPECT_EQ(whole.at(596, 100).a, 0);
}

TEST(GraphTile, BadArgumentsAreRefused) {
  const Graph graph = reference_graph();
  EXPECT_THROW(graph_tile_png(graph, {0, 0, 0, 1}, 10, 10), std::invalid_argument);
  EXPECT_THROW(graph_tile_png(graph, {0, 0, 1, kNaNForTiles}, 10, 10), std::invalid_argument);
  EXPECT_THROW(graph_tile_png(graph, {0, 0, 1e-9, 1}, 10, 10), std::invalid_argument);
  EXPECT_THROW(graph_tile_png(graph, {0, 0, 1, 1}, 0, 10), std::invalid_argument);
  EXPECT_THROW(graph_tile_png(graph, {0, 0, 1, 1}, 10, 4097), std::invalid_argument);
  trg::render::TileOptions o;
  o.line_px = 0.0;
  EXPECT_THROW(graph_tile_png(graph, {0, 0, 1, 1}, 10, 10, o), std::invalid_argument);
  // a hand-made graph with a node absurdly far away: drawn without trouble
  Graph far(0.0, 0.0, 10.0, 10.0, 1.0);
  far.add_node({5.05, 4.95, 0.0});  // the centre of pixel (50, 50)
  far.add_node({1e300, 4.95, 0.0});
  far.add_edge(0, 1, 1.0, 0.9);
  TileInfo info;
  const Tile t(graph_tile_png(far, {0.0, 0.0, 10.0, 10.0}, 100, 100, {}, &info));
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(info.edges_drawn, 1);
  EXPECT_EQ(t.at(75, 50).a, 255) << "the edge runs east from (5, 5)";
  EXPECT_GT(t.at(75, 50).r, 230);
  EXPECT_EQ(t.at(25, 50).a, 0);
  EXPECT_EQ(t.at(75, 52).a, 0);
}

// ---- charts ----------------------------------------------------------------------------------

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Colour kRed{0.8, 0.1, 0.1}, kBlue{0.1, 0.2, 0.8};

bool same_colour(const Rgb& c, const Colour& want, int tol = 3) {
  return std::abs(c.r - static_cast<int>(std::lround(want.r * 255))) <= tol &&
         std::abs(c.g - static_cast<int>(std::lround(want.g * 255))) <= tol &&
         std::abs(c.b - static_cast<int>(std::lround(want.b * 255))) <= tol;
}

/// Runs [first, last] of pixels of colour `want` in row v that are at least min_len long.
std::vector<std::pair<int, int>> runs_in_row(const Image& img, int v, const Colour& want, int min_len) {
  std::vector<std::pair<int, int>> runs;
  int start = -1;
  for (int u = 0; u <= img.width(); ++u) {
    const bool hit = u < img.width() && same_colour(img.at(u, v), want);
    if (hit && start < 0) start = u;
    if (!hit && start >= 0) {
      if (u - start >= min_len) runs.emplace_back(start, u - 1);
      start = -1;
    }
  }
  return runs;
}

Series series(const std::string& label, std::vector<double> y, Colour colour) {
  Series s;
  s.label = label;
  for (std::size_t i = 0; i < y.size(); ++i) s.x.push_back(static_cast<double>(i));
  s.y = std::move(y);
  s.colour = colour;
  return s;
}

/// One panel over x = 0..10: red at y = 0.37 (NaN at x = 5 when `gap`), blue at y = 1.
std::vector<Panel> two_lines(bool gap) {
  std::vector<double> red(11, 0.37);
  if (gap) red[5] = kNaN;
  Panel p;
  p.title = "two lines";
  p.y_label = "value";
  p.series = {series("red", red, kRed), series("blue", std::vector<double>(11, 1.0), kBlue)};
  return {p};
}

TEST(RenderChart, ImageSizeFollowsWidthAndPanels) {
  struct Case {
    int width, panel_height, panels;
  };
  for (const Case c : {Case{900, 260, 3}, Case{300, 100, 1}, Case{640, 180, 2}}) {
    std::vector<Panel> panels(c.panels, two_lines(false).front());
    const std::string file = temp_file("chart_size.png");
    render_chart_png(file, panels, "t [s]", c.width, c.panel_height);
    const Image img(file);
    ASSERT_TRUE(img.ok());
    EXPECT_EQ(img.width(), c.width);
    EXPECT_EQ(img.height(), c.panels * c.panel_height + trg::render::chart_x_axis_px);
  }
}

TEST(RenderChart, ConstantSeriesIsALineInItsColour) {
  const std::string file = temp_file("chart_lines.png");
  render_chart_png(file, two_lines(false), "x");
  const Image img(file);
  ASSERT_TRUE(img.ok());
  ASSERT_EQ(img.width(), 900);
  // each constant series is one horizontal run across most of the plot, blue (y = 1) above red
  int red_row = -1, blue_row = -1;
  for (int v = 0; v < img.height(); ++v) {
    const auto red = runs_in_row(img, v, kRed, 600), blue = runs_in_row(img, v, kBlue, 600);
    if (!red.empty() && red_row < 0) red_row = v;
    if (!blue.empty() && blue_row < 0) blue_row = v;
  }
  ASSERT_GE(red_row, 0);
  ASSERT_GE(blue_row, 0);
  EXPECT_LT(blue_row, red_row);
  EXPECT_LT(red_row, 260);  // inside the one panel
  // the background away from the lines is white
  const Rgb bg = img.at(450, (red_row + blue_row) / 2 + 7);
  EXPECT_TRUE(bg.r >= 220 && bg.g >= 220 && bg.b >= 220) << bg.r << "," << bg.g << "," << bg.b;
}

TEST(RenderChart, NanBreaksTheLine) {
  const std::string file = temp_file("chart_gap.png");
  render_chart_png(file, two_lines(true), "x");
  const Image img(file);
  ASSERT_TRUE(img.ok());
  bool found = false;
  for (int v = 0; v < img.height() && !found; ++v) {
    const auto runs = runs_in_row(img, v, kRed, 40);
    if (runs.size() != 2) continue;
    found = true;
    // x = 0..4 and 6..10: the gap is about a fifth of the line's length
    const double span = runs[1].second - runs[0].first, gap = runs[1].first - runs[0].second;
    EXPECT_GT(gap / span, 0.15);
    EXPECT_LT(gap / span, 0.25);
    // at x = 4.5, in the gap, the line's row stays background
    const Rgb c = img.at(runs[0].second + static_cast<int>(gap / 4), v);
    EXPECT_TRUE(c.r == 255 && c.g == 255 && c.b == 255) << c.r << "," << c.g << "," << c.b;
  }
  EXPECT_TRUE(found) << "no row with the red line in two pieces";
}

/// First row with a legend swatch (a run of 15 to 30 px) of colour `want`, -1 when none.
int swatch_row(const Image& img, const Colour& want) {
  for (int v = 0; v < img.height(); ++v)
    for (const auto& [a, b] : runs_in_row(img, v, want, 15))
      if (b - a + 1 <= 30) return v;
  return -1;
}

TEST(RenderChart, LegendShowsTheLabelledSeries) {
  // labelled red, unlabelled blue: a red swatch in the header row above the plot, no blue one
  std::vector<Panel> panels = two_lines(false);
  panels[0].series[1].label.clear();
  const std::string file = temp_file("chart_legend.png");
  render_chart_png(file, panels, "x");
  const Image img(file);
  ASSERT_TRUE(img.ok());
  const int red = swatch_row(img, kRed);
  EXPECT_GE(red, 0);
  EXPECT_LT(red, 30);
  EXPECT_EQ(swatch_row(img, kBlue), -1);

  // a title too long to share its row: the legend moves into a box inside the plot
  panels[0].title = std::string(120, 'W');
  render_chart_png(file, panels, "x");
  const Image boxed(file);
  ASSERT_TRUE(boxed.ok());
  EXPECT_GE(swatch_row(boxed, kRed), 30);
}

TEST(RenderChart, EmptyNanAndSinglePointSeriesAreFine) {
  Panel a;
  a.title = "nothing";
  a.series = {Series{"empty", {}, {}, kRed}, Series{"all NaN", {0.0, 1.0}, {kNaN, kNaN}, kBlue}};
  Panel b;
  b.title = "one point";
  b.y_from_zero = false;
  b.series = {Series{"", {3.0}, {-2.0}, kRed}};
  const std::string file = temp_file("chart_degenerate.png");
  render_chart_png(file, {a, b}, "x", 400, 150);
  const Image img(file);
  ASSERT_TRUE(img.ok());
  EXPECT_EQ(img.height(), 2 * 150 + trg::render::chart_x_axis_px);
}

TEST(RenderChart, SameInputGivesIdenticalBytes) {
  const std::string fa = temp_file("chart_same_a.png"), fb = temp_file("chart_same_b.png");
  std::vector<Panel> panels = two_lines(true);
  panels.push_back(two_lines(false).front());
  render_chart_png(fa, panels, "t [s]");
  render_chart_png(fb, panels, "t [s]");
  const std::string a = read_bytes(fa), b = read_bytes(fb);
  ASSERT_GT(a.size(), 100u);
  EXPECT_EQ(a, b);
}

TEST(RenderChart, BadInputThrows) {
  const std::string file = temp_file("chart_bad.png");
  EXPECT_THROW(render_chart_png(file, {}, "x"), std::invalid_argument);
  Panel no_series;
  no_series.title = "empty";
  EXPECT_THROW(render_chart_png(file, {no_series}, "x"), std::invalid_argument);
  Panel mismatch;
  mismatch.series = {Series{"bad", {0.0, 1.0, 2.0}, {1.0, 2.0}, kRed}};
  try {
    render_chart_png(file, {mismatch}, "x");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'bad'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(render_chart_png(file, two_lines(false), "x", 299), std::invalid_argument);
  EXPECT_THROW(render_chart_png(file, two_lines(false), "x", 900, 99), std::invalid_argument);
  EXPECT_THROW(render_chart_png(file, std::vector<Panel>(200, two_lines(false).front()), "x", 900, 200),
               std::invalid_argument);  // 40048 px high

  const std::string unwritable = ::testing::TempDir() + "trg_no_such_dir/sub/chart.png";
  try {
    render_chart_png(unwritable, two_lines(false), "x");
    FAIL() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write PNG '" + unwritable + "'"), std::string::npos) << e.what();
  }
}

}  // namespace
