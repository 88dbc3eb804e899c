// trg: pictures of terrain, graph and paths, and charts (cairo). Not part of the core.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "trg/graph.hpp"
#include "trg/terrain.hpp"

namespace trg {
class ZoneMask;
}

namespace trg::render {

/// An RGB colour with components in [0, 1].
struct Colour {
  double r = 0, g = 0, b = 0;
};

/// A path to draw.
struct PathLayer {
  std::vector<Point3> points;
  Colour colour{0.0, 0.75, 0.15};
  double width_px = 3.0;
  std::string label;  ///< drawn in the legend when not empty
};

/// How render_png draws the graph's edges and nodes.
enum class GraphDrawing {
  /// Pixels when the graph is fine on the picture (its median edge shorter than 2 px) or big
  /// (over 200,000 live edges), else Lines.
  Automatic,
  /// Each edge a cairo stroke and each node a cairo disc: exact antialiased shapes; about 10 us
  /// per edge, so minutes for millions of edges.
  Lines,
  /// Straight into the picture's pixels: per pixel, the coverage of the edges of each risk level
  /// (a 1 px line, round caps, as cairo draws it), then the levels composited white to red as
  /// Lines composites them, riskiest on top; nodes likewise. The same look, per pixel rather
  /// than per shape: a 400 m graph (5.2 M edges) in well under a second.
  Pixels,
};

/// What to draw and how big.
struct RenderOptions {
  /// Longest side of the picture in pixels (the map is scaled to fit, keeping its aspect).
  int max_side_px = 1200;
  bool draw_edges = true;
  bool draw_nodes = false;
  /// Edge weights at or above this value are drawn fully red (white at w = 0).
  double w_full_red = 0.5;
  /// Start (a white disc in a black ring) and goal (a black diamond), also in the legend with
  /// their coordinates.
  std::optional<Point2> start, goal;
  std::string title;
  /// Axes along the bottom and left edges with the map's coordinates in metres.
  bool axes = true;
  GraphDrawing graph_drawing = GraphDrawing::Automatic;
  /// Called now and then with the share of the picture done, in [0, 1] (a progress display).
  /// It may throw to abandon the picture (an earlier file stays as it was).
  std::function<void(double fraction)> progress;
  /// Keep-out zones, allowed areas and avoid zones (issue 16) on the map's grid, drawn per cell
  /// over the terrain and under the graph and paths: keep-out cells dark red, hatched; cells
  /// outside the allowed areas greyed; avoid cells orange, stronger with the factor; the
  /// boundaries between kinds outlined; a legend row for each kind present. Null or an empty
  /// mask: the picture is as without zones, byte for byte. A mask on another grid than the
  /// map's is refused (std::invalid_argument). The caller keeps it alive during the call.
  const ZoneMask* zones = nullptr;
};

/// What render_png drew.
struct RenderInfo {
  int width = 0, height = 0;   ///< of the picture [px]
  bool graph_as_pixels = false;  ///< the graph was drawn per pixel (GraphDrawing::Pixels)
  double median_edge_px = 0.0;   ///< median length of the live edges on the picture [px]
  int edges_drawn = 0;           ///< live edges with finite ends
  int zone_legend_rows = 0;      ///< legend rows for zone kinds (keep-out, outside allowed, avoid)
};

/// Draws a hillshade of the map (unknown cells hatched grey), the graph's edges coloured
/// white-to-red by w, the paths, start and goal, axes in metres, a legend of the paths, start and
/// goal, a scale bar and the edge-risk colour bar over w in [0, 1], and writes a
/// PNG. `graph` may be null. Throws std::runtime_error (trg::io::IoError) naming the file if it
/// cannot be written. Pictures are written atomically (trg/atomic_file.hpp): on any error a good
/// earlier file under the name stays as it was. Big graphs are drawn per pixel (GraphDrawing).
RenderInfo render_png(const std::string& file, const ElevationMap& map, const Graph* graph,
                const std::vector<PathLayer>& paths, const RenderOptions& options = {});

// ---- graph tiles (a viewer's level of detail) -------------------------------------------------

/// What to draw on a graph tile.
struct TileOptions {
  /// Edge weights at or above this value are drawn fully red (white at w = 0), as in RenderOptions.
  double w_full_red = 0.5;
  /// Line width [px] of an edge (cairo's 1 px line of render_png at 1200 px).
  double line_px = 1.0;
  /// Edges are found from their nodes near the box: those within this distance [m] of it. An
  /// edge longer than this whose two ends lie farther from the box is missed (TRG edges are
  /// at most about r_exp + r_robot long).
  double max_edge_m = 2.0;
};

/// What graph_tile_png drew.
struct TileInfo {
  int edges_drawn = 0;   ///< live edges with finite ends near the box
  int nodes_looked = 0;  ///< nodes visited through the spatial index
};

/// One tile of the graph for a viewer that shows big graphs by level of detail: the live edges
/// over the world box `box` (x0 < x1, y0 < y1; north up) drawn per pixel on a transparent
/// width x height picture, white to red by w and riskiest on top, as render_png draws them
/// (GraphDrawing::Pixels); returned as PNG bytes. A zoomed-out tile shows the risk carpet, a
/// zoomed-in one the edges themselves. Only nodes near the box are visited (the graph's spatial
/// index), so a tile costs what it shows, not the graph's size. Throws std::invalid_argument for
/// a box that is not finite or not 1e-6 m to 1e9 m a side, or a size outside [1, 4096] px.
std::string graph_tile_png(const Graph& graph, const Box& box, int width, int height, const TileOptions& options = {},
                           TileInfo* info = nullptr);

// ---- charts ----------------------------------------------------------------------------------

/// One line of a chart: y[i] over x[i], drawn in order; a non-finite x or y breaks the line.
struct Series {
  std::string label;  ///< shown in the panel's legend when not empty
  std::vector<double> x, y;
  Colour colour{0.12, 0.47, 0.71};
};

/// One plot of a chart: its own y axis, title, legend and series.
struct Panel {
  std::string title, y_label;
  std::vector<Series> series;
  /// The y axis includes 0 (else it spans the data only).
  bool y_from_zero = true;
};

/// Height [px] of the strip below the last panel that holds the shared x axis' tick labels and
/// its label.
inline constexpr int chart_x_axis_px = 48;

/// Writes a PNG, white background, of the panels stacked top to bottom, each panel_height_px
/// high (title and legend on top, then the plot), sharing the x axis (range of all the series'
/// finite x; label x_label, tick labels below the last panel): width_px x
/// (panels.size() * panel_height_px + chart_x_axis_px) pixels. Ticks at round values (1-2-5
/// steps). The same input gives the same bytes. Throws std::invalid_argument when there are no
/// panels, a panel has no series, a series' x and y differ in size, width_px is not in
/// [300, 20000] or panel_height_px not in [100, 20000] (or the picture would be taller than
/// 32767 px); std::runtime_error naming the file if it cannot be written.
void render_chart_png(const std::string& file, const std::vector<Panel>& panels, const std::string& x_label,
                      int width_px = 900, int panel_height_px = 260);

}  // namespace trg::render
