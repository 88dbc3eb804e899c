// trg: pictures of terrain, graph and paths (cairo). Not part of the core.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "trg/graph.hpp"
#include "trg/terrain.hpp"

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

/// What to draw and how big.
struct RenderOptions {
  /// Longest side of the picture in pixels (the map is scaled to fit, keeping its aspect).
  int max_side_px = 1200;
  bool draw_edges = true;
  bool draw_nodes = false;
  /// Edge weights at or above this value are drawn fully red (white at w = 0).
  double w_full_red = 0.5;
  std::optional<Point2> start, goal;
  std::string title;
};

/// Draws a hillshade of the map (unknown cells hatched grey), the graph's edges coloured
/// white-to-red by w, the paths, start and goal, a scale bar and a colour legend, and writes a
/// PNG. `graph` may be null. Throws std::runtime_error naming the file if it cannot be written.
void render_png(const std::string& file, const ElevationMap& map, const Graph* graph,
                const std::vector<PathLayer>& paths, const RenderOptions& options = {});

}  // namespace trg::render
