// trg: pictures of terrain, graph and paths, drawn with cairo.
//
// Layers, bottom to top: the hillshaded terrain (unknown cells hatched grey), the graph's edges
// coloured white -> red by risk w (riskiest on top), its nodes, the paths, the start and goal
// markers, and the overlays (title, path legend, scale bar, edge-risk legend).
//
// Picture geometry: the longest side of the map is options.max_side_px pixels, `scale` px per
// metre. Pixel (u, v) has its centre at world x = x_min + (u + 0.5) / scale,
// y = y_max - (v + 0.5) / scale, so image row 0 shows map row 0 (north up) and every pixel takes
// the colour of the cell under its centre (nearest-cell down- or upsampling).
#include "trg/render.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>

namespace trg::render {
namespace {

// ---- RAII for cairo objects ------------------------------------------------------------------
struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
struct PatternDeleter {
  void operator()(cairo_pattern_t* p) const { cairo_pattern_destroy(p); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;
using PatternPtr = std::unique_ptr<cairo_pattern_t, PatternDeleter>;

constexpr double kPi = 3.14159265358979323846;

/// World <-> pixel mapping and the size factor for markers, text and lines.
struct View {
  double x_min = 0, y_max = 0;
  double scale = 1;  ///< px per metre
  int width = 0, height = 0;
  double ui = 1;  ///< 1 at 1200 px, so decorations keep their look at any size
  double u(double x) const { return (x - x_min) * scale; }
  double v(double y) const { return (y_max - y) * scale; }
};

void set_colour(cairo_t* cr, const Colour& c, double alpha = 1.0) {
  cairo_set_source_rgba(cr, c.r, c.g, c.b, alpha);
}

std::uint32_t to_byte(double c) {
  return static_cast<std::uint32_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

/// An opaque ARGB32 pixel (alpha 255, so premultiplication does not matter).
std::uint32_t argb(double r, double g, double b) {
  return 0xFF000000u | (to_byte(r) << 16) | (to_byte(g) << 8) | to_byte(b);
}

// ---- terrain ---------------------------------------------------------------------------------

/// Height of cell (r, c), NaN when it is unknown or off the map.
double height_or_nan(const ElevationMap& m, int r, int c) {
  return m.contains(Cell{r, c}) ? static_cast<double>(m.at(r, c))
                                : std::numeric_limits<double>::quiet_NaN();
}

/// dz/ds at a cell from its neighbours before (zm) and after (zp) it along one axis: a central
/// difference, one-sided when one neighbour is unknown, 0 when both are.
double derivative(double zm, double z0, double zp, double res) {
  const bool has_m = !std::isnan(zm), has_p = !std::isnan(zp);
  if (has_m && has_p) return (zp - zm) / (2.0 * res);
  if (has_p) return (zp - z0) / res;
  if (has_m) return (z0 - zm) / res;
  return 0.0;
}

/// Lambertian hillshade in [0, 1] of a known cell, lit from the north-west (azimuth 315 deg)
/// at 45 deg elevation. Gradients are in metres per metre, without exaggeration.
double hillshade(const ElevationMap& m, int r, int c) {
  const double z0 = m.at(r, c), res = m.resolution();
  // x east = increasing column; y north = decreasing row
  const double dzdx = derivative(height_or_nan(m, r, c - 1), z0, height_or_nan(m, r, c + 1), res);
  const double dzdy = derivative(height_or_nan(m, r + 1, c), z0, height_or_nan(m, r - 1, c), res);
  const double elevation = kPi / 4.0, azimuth = 7.0 * kPi / 4.0;
  const double lx = std::cos(elevation) * std::sin(azimuth);
  const double ly = std::cos(elevation) * std::cos(azimuth);
  const double lz = std::sin(elevation);
  // surface normal (-dzdx, -dzdy, 1) / |.| dotted with the light direction
  const double n = std::sqrt(dzdx * dzdx + dzdy * dzdy + 1.0);
  return std::max(0.0, (-dzdx * lx - dzdy * ly + lz) / n);
}

/// Terrain tint for a height fraction t in [0, 1]: greenish brown -> ochre -> light tan.
Colour height_tint(double t) {
  static constexpr Colour stops[3] = {{0.42, 0.49, 0.30}, {0.66, 0.60, 0.42}, {0.91, 0.85, 0.70}};
  t = std::clamp(t, 0.0, 1.0) * 2.0;
  const int i = std::min(1, static_cast<int>(t));
  const double f = t - i;
  const Colour &a = stops[i], &b = stops[i + 1];
  return {a.r + f * (b.r - a.r), a.g + f * (b.g - a.g), a.b + f * (b.b - a.b)};
}

/// Writes the terrain straight into the pixels of an ARGB32 surface.
void draw_terrain(cairo_surface_t* surface, const ElevationMap& map, const View& view) {
  // the cell under each pixel centre; rows and columns map independently
  std::vector<int> col_of(view.width), row_of(view.height);
  for (int u = 0; u < view.width; ++u) {
    const double x = map.x_min() + (u + 0.5) / view.scale;
    col_of[u] = std::clamp(map.cell_of({x, map.y_max()}).col, 0, map.cols() - 1);
  }
  for (int v = 0; v < view.height; ++v) {
    const double y = map.y_max() - (v + 0.5) / view.scale;
    row_of[v] = std::clamp(map.cell_of({map.x_min(), y}).row, 0, map.rows() - 1);
  }
  const auto [lo, hi] = map.height_range();
  const double span = (hi > lo) ? static_cast<double>(hi) - lo : 0.0;

  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const std::uint32_t hatch_light = argb(0.84, 0.84, 0.84), hatch_dark = argb(0.64, 0.64, 0.64);
  for (int v = 0; v < view.height; ++v) {
    auto* px = reinterpret_cast<std::uint32_t*>(data + static_cast<std::size_t>(v) * stride);
    const int r = row_of[v];
    for (int u = 0; u < view.width; ++u) {
      const int c = col_of[u];
      const double z = map.at(r, c);
      if (std::isnan(z)) {  // unknown: light grey with dark diagonal stripes
        px[u] = ((u + v) % 10 < 3) ? hatch_dark : hatch_light;
        continue;
      }
      const Colour tint = height_tint(span > 0.0 ? (z - lo) / span : 0.5);
      // a flat cell gets ~0.89 of its tint, a slope facing the light up to 1.15 (clamped)
      const double light = 0.25 + 0.9 * hillshade(map, r, c);
      px[u] = argb(tint.r * light, tint.g * light, tint.b * light);
    }
  }
  cairo_surface_mark_dirty(surface);
}

// ---- graph and paths -------------------------------------------------------------------------

/// Position of an edge weight on the white (0) -> red (1) ramp.
double risk_fraction(double w, double w_full_red) {
  if (std::isnan(w)) return 1.0;  // undefined risk: show it as dangerous
  if (!(w_full_red > 0.0)) return w >= w_full_red ? 1.0 : 0.0;
  return std::clamp(w / w_full_red, 0.0, 1.0);
}

Colour risk_colour(double t) { return {1.0, 1.0 - t, 1.0 - t}; }

bool finite_xy(const Point3& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

void draw_edges(cairo_t* cr, const Graph& graph, const View& view, double w_full_red) {
  // order by risk (ties by index), so the red edges end up on top
  std::vector<double> t(graph.edge_count());
  for (int e = 0; e < graph.edge_count(); ++e) t[e] = risk_fraction(graph.edge(e).w, w_full_red);
  std::vector<int> order(graph.edge_count());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return t[a] < t[b] || (t[a] == t[b] && a < b); });

  cairo_set_line_width(cr, std::max(1.0, view.ui));
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  // edges whose colours round to the same 8-bit value go into one path and one stroke
  std::size_t i = 0;
  while (i < order.size()) {
    const long level = std::lround(t[order[i]] * 255.0);
    for (; i < order.size() && std::lround(t[order[i]] * 255.0) == level; ++i) {
      const Edge& e = graph.edge(order[i]);
      if (!e.alive) continue;
      const Point3 &a = graph.node(e.a).p, &b = graph.node(e.b).p;
      if (!finite_xy(a) || !finite_xy(b)) continue;
      cairo_move_to(cr, view.u(a.x), view.v(a.y));
      cairo_line_to(cr, view.u(b.x), view.v(b.y));
    }
    set_colour(cr, risk_colour(static_cast<double>(level) / 255.0));
    cairo_stroke(cr);
  }
}

void draw_nodes(cairo_t* cr, const Graph& graph, const View& view) {
  const double radius = std::max(1.5, 2.0 * view.ui);
  const struct {
    NodeState state;
    Colour colour;
  } styles[] = {{NodeState::Valid, {0.05, 0.15, 0.55}},
                {NodeState::Frontier, {1.0, 0.55, 0.0}},
                {NodeState::Invalid, {0.0, 0.0, 0.0}}};
  for (const auto& style : styles) {
    for (const Node& n : graph.nodes()) {
      if (n.state != style.state || !finite_xy(n.p)) continue;
      cairo_new_sub_path(cr);
      cairo_arc(cr, view.u(n.p.x), view.v(n.p.y), radius, 0.0, 2.0 * kPi);
    }
    set_colour(cr, style.colour);
    cairo_fill(cr);
  }
}

/// Adds a path's polyline to the current path; non-finite points break it.
void add_polyline(cairo_t* cr, const std::vector<Point3>& points, const View& view) {
  bool drawing = false;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point3& p = points[i];
    if (!finite_xy(p)) {
      drawing = false;
      continue;
    }
    const double u = view.u(p.x), v = view.v(p.y);
    if (!drawing) cairo_move_to(cr, u, v);
    // a lone point becomes a zero-length segment, which the round cap shows as a dot
    const bool lone = !drawing && (i + 1 == points.size() || !finite_xy(points[i + 1]));
    if (drawing || lone) cairo_line_to(cr, u, v);
    drawing = true;
  }
}

void draw_path(cairo_t* cr, const PathLayer& layer, const View& view) {
  const double width = std::isfinite(layer.width_px) ? std::max(0.5, layer.width_px) : 3.0;
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  add_polyline(cr, layer.points, view);
  // a thin dark casing keeps the path readable on any background
  cairo_set_source_rgba(cr, 0.0, 0.0, 0.0, 0.45);
  cairo_set_line_width(cr, width + 2.0 * view.ui);
  cairo_stroke_preserve(cr);
  set_colour(cr, layer.colour);
  cairo_set_line_width(cr, width);
  cairo_stroke(cr);
}

/// A filled circle with a white outline (start and goal).
void draw_marker(cairo_t* cr, Point2 p, const Colour& fill, const View& view) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) return;
  cairo_new_path(cr);
  cairo_arc(cr, view.u(p.x), view.v(p.y), std::max(5.0, 8.0 * view.ui), 0.0, 2.0 * kPi);
  set_colour(cr, fill);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
  cairo_set_line_width(cr, std::max(1.5, 2.5 * view.ui));
  cairo_stroke(cr);
}

// ---- overlays --------------------------------------------------------------------------------

/// Black text with its baseline starting at (x, y), haloed in white for any background.
void halo_text(cairo_t* cr, double x, double y, const std::string& text, const View& view) {
  cairo_new_path(cr);
  cairo_move_to(cr, x, y);
  cairo_text_path(cr, text.c_str());
  cairo_set_source_rgba(cr, 1.0, 1.0, 1.0, 0.9);
  cairo_set_line_width(cr, 3.0 * view.ui);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_stroke_preserve(cr);
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_fill(cr);
}

double text_advance(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  return ext.x_advance;
}

/// A translucent white box with a thin grey border.
void panel(cairo_t* cr, double x, double y, double w, double h, const View& view) {
  cairo_new_path(cr);
  cairo_rectangle(cr, x, y, w, h);
  cairo_set_source_rgba(cr, 1.0, 1.0, 1.0, 0.85);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  cairo_set_line_width(cr, std::max(1.0, view.ui));
  cairo_stroke(cr);
}

void select_font(cairo_t* cr, double size, bool bold = false) {
  cairo_select_font_face(cr, "sans", CAIRO_FONT_SLANT_NORMAL,
                         bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
}

void draw_title(cairo_t* cr, const std::string& title, const View& view) {
  select_font(cr, 18.0 * view.ui, true);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, title.c_str(), &ext);
  const double x = 0.5 * view.width - (ext.x_bearing + 0.5 * ext.width);
  halo_text(cr, x, 8.0 * view.ui - ext.y_bearing, title, view);
}

/// Legend box in the top-left corner: a colour swatch and the label of each labelled path.
void draw_path_legend(cairo_t* cr, const std::vector<PathLayer>& paths, const View& view) {
  const double font = 13.0 * view.ui, pad = 6.0 * view.ui, row = 1.5 * font;
  const double swatch = 24.0 * view.ui, gap = 6.0 * view.ui;
  select_font(cr, font);
  double text_w = 0.0;
  int rows = 0;
  for (const PathLayer& p : paths)
    if (!p.label.empty()) {
      text_w = std::max(text_w, text_advance(cr, p.label));
      ++rows;
    }
  if (rows == 0) return;
  const double x0 = 8.0 * view.ui, y0 = 8.0 * view.ui;
  panel(cr, x0, y0, 2.0 * pad + swatch + gap + text_w, 2.0 * pad + rows * row, view);
  double y = y0 + pad + 0.5 * row;  // centre line of the current row
  for (const PathLayer& p : paths) {
    if (p.label.empty()) continue;
    cairo_new_path(cr);
    cairo_move_to(cr, x0 + pad, y);
    cairo_line_to(cr, x0 + pad + swatch, y);
    set_colour(cr, p.colour);
    cairo_set_line_width(cr, std::clamp(p.width_px, 1.0, 0.5 * row));
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    cairo_stroke(cr);
    cairo_move_to(cr, x0 + pad + swatch + gap, y + 0.35 * font);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_show_text(cr, p.label.c_str());
    y += row;
  }
}

/// The 1-2-5 series length [m] closest (in ratio) to `target` metres.
double round_length(double target) {
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  double best = decade;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    const double len = m * decade;
    if (std::abs(std::log(len / target)) < std::abs(std::log(best / target))) best = len;
  }
  return best;
}

/// Scale bar in the bottom-left corner, about a fifth of the image width long.
void draw_scale_bar(cairo_t* cr, const View& view) {
  const double metres = round_length(view.width / 5.0 / view.scale);
  const double len = metres * view.scale, bar_h = 6.0 * view.ui;
  const double x0 = 10.0 * view.ui, y0 = view.height - 10.0 * view.ui - bar_h;
  cairo_new_path(cr);
  cairo_rectangle(cr, x0, y0, len, bar_h);
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
  cairo_set_line_width(cr, std::max(1.0, 1.5 * view.ui));
  cairo_stroke(cr);
  char label[32];
  std::snprintf(label, sizeof label, "%g m", metres);
  select_font(cr, 13.0 * view.ui, true);
  halo_text(cr, x0, y0 - 5.0 * view.ui, label, view);
}

/// White -> red gradient bar in the bottom-right corner explaining the edge colours.
void draw_risk_legend(cairo_t* cr, double w_full_red, const View& view) {
  const double font = 12.0 * view.ui, pad = 6.0 * view.ui;
  const double bar_w = 120.0 * view.ui, bar_h = 10.0 * view.ui;
  const double box_w = bar_w + 2.0 * pad, box_h = 2.0 * pad + bar_h + 1.6 * font;
  const double bx = view.width - 10.0 * view.ui - box_w, by = view.height - 10.0 * view.ui - box_h;
  panel(cr, bx, by, box_w, box_h, view);

  const double x0 = bx + pad, y0 = by + pad;
  PatternPtr ramp(cairo_pattern_create_linear(x0, 0.0, x0 + bar_w, 0.0));
  cairo_pattern_add_color_stop_rgb(ramp.get(), 0.0, 1.0, 1.0, 1.0);
  cairo_pattern_add_color_stop_rgb(ramp.get(), 1.0, 1.0, 0.0, 0.0);
  cairo_new_path(cr);
  cairo_rectangle(cr, x0, y0, bar_w, bar_h);
  cairo_set_source(cr, ramp.get());
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_set_line_width(cr, std::max(1.0, 0.8 * view.ui));
  cairo_stroke(cr);

  char right[48];
  std::snprintf(right, sizeof right, "w >= %g", w_full_red);
  select_font(cr, font);
  const double baseline = y0 + bar_h + 1.2 * font;
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_move_to(cr, x0, baseline);
  cairo_show_text(cr, "w = 0");
  cairo_move_to(cr, x0 + bar_w - text_advance(cr, right), baseline);
  cairo_show_text(cr, right);
}

}  // namespace

void render_png(const std::string& file, const ElevationMap& map, const Graph* graph,
                const std::vector<PathLayer>& paths, const RenderOptions& options) {
  if (map.empty()) throw std::invalid_argument("render_png: the elevation map is empty");
  if (options.max_side_px < 16 || options.max_side_px > 20000)
    throw std::invalid_argument("render_png: max_side_px must be in [16, 20000], got " +
                                std::to_string(options.max_side_px));

  // the longest side gets exactly max_side_px pixels, the other one keeps the aspect
  View view;
  const int side = options.max_side_px, longest = std::max(map.rows(), map.cols());
  const auto fit = [&](int cells) {
    return std::max(1, static_cast<int>(std::lround(static_cast<double>(cells) * side / longest)));
  };
  view.x_min = map.x_min();
  view.y_max = map.y_max();
  view.scale = side / (longest * map.resolution());
  view.width = map.cols() >= map.rows() ? side : fit(map.cols());
  view.height = map.rows() >= map.cols() ? side : fit(map.rows());
  view.ui = std::max(0.75, side / 1200.0);

  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, view.width, view.height));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("render_png: cannot create the image: ") +
                             cairo_status_to_string(cairo_surface_status(surface.get())));
  draw_terrain(surface.get(), map, view);

  ContextPtr context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  const bool edges = graph != nullptr && options.draw_edges;
  if (edges) draw_edges(cr, *graph, view, options.w_full_red);
  if (graph != nullptr && options.draw_nodes) draw_nodes(cr, *graph, view);
  for (const PathLayer& layer : paths) draw_path(cr, layer, view);
  if (options.start) draw_marker(cr, *options.start, {0.1, 0.35, 0.95}, view);
  if (options.goal) draw_marker(cr, *options.goal, {0.9, 0.05, 0.05}, view);

  if (!options.title.empty()) draw_title(cr, options.title, view);
  draw_path_legend(cr, paths, view);
  draw_scale_bar(cr, view);
  if (edges) draw_risk_legend(cr, options.w_full_red, view);

  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("render_png: drawing failed: ") +
                             cairo_status_to_string(cairo_status(cr)));
  cairo_surface_flush(surface.get());
  const cairo_status_t status = cairo_surface_write_to_png(surface.get(), file.c_str());
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("cannot write PNG '" + file + "': " + cairo_status_to_string(status));
}

}  // namespace trg::render
