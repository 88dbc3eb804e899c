// trg: pictures of terrain, graph and paths, drawn with cairo.
//
// Layers, bottom to top: the hillshaded terrain (unknown cells hatched grey), the graph's edges
// coloured white -> red by risk w (riskiest on top), its nodes, the paths, the start and goal
// markers, and the overlays (title, path legend, scale bar, edge-risk legend). Edges and nodes
// are cairo shapes, or, for graphs that are big or fine on the picture, coverage computed per
// pixel with the same look (GraphDrawing::Pixels; described above Coverage).
//
// Picture geometry: the longest side of the map is options.max_side_px pixels, `scale` px per
// metre. Pixel (u, v) has its centre at world x = x_min + (u + 0.5) / scale,
// y = y_max - (v + 0.5) / scale, so image row 0 shows map row 0 (north up) and every pixel takes
// the colour of the cell under its centre (nearest-cell down- or upsampling).
//
// Charts (render_chart_png) share the cairo helpers, the text and the 1-2-5 rounding with the
// map pictures; their layout is described above draw_chart_panel.
#include "trg/render.hpp"

#include <cairo.h>

#include "trg/atomic_file.hpp"
#include "trg/zones.hpp"

#include <functional>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <utility>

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

/// The cell under each pixel centre: its column per pixel column and its row per pixel row (rows
/// and columns map independently).
std::pair<std::vector<int>, std::vector<int>> cells_under_pixels(const ElevationMap& map, const View& view) {
  std::vector<int> col_of(view.width), row_of(view.height);
  for (int u = 0; u < view.width; ++u) {
    const double x = map.x_min() + (u + 0.5) / view.scale;
    col_of[u] = std::clamp(map.cell_of({x, map.y_max()}).col, 0, map.cols() - 1);
  }
  for (int v = 0; v < view.height; ++v) {
    const double y = map.y_max() - (v + 0.5) / view.scale;
    row_of[v] = std::clamp(map.cell_of({map.x_min(), y}).row, 0, map.rows() - 1);
  }
  return {std::move(col_of), std::move(row_of)};
}

/// Writes the terrain straight into the pixels of an ARGB32 surface.
void draw_terrain(cairo_surface_t* surface, const ElevationMap& map, const View& view,
                  const std::function<void(double)>& progress) {
  const auto [col_of, row_of] = cells_under_pixels(map, view);
  const auto [lo, hi] = map.height_range();
  const double span = (hi > lo) ? static_cast<double>(hi) - lo : 0.0;

  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const std::uint32_t hatch_light = argb(0.84, 0.84, 0.84), hatch_dark = argb(0.64, 0.64, 0.64);
  for (int v = 0; v < view.height; ++v) {
    if (progress && (v & 63) == 0) progress(static_cast<double>(v) / view.height);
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

// ---- zones (issue 16) ------------------------------------------------------------------------
//
// Per pixel, the zone of the cell under its centre, composited over the terrain (so both graph
// drawings show it under the graph): keep-out cells dark red at kKeepOutAlpha with opaque
// diagonal stripes (a hatch that reads as "never" also where the tint is faint), cells outside
// every allowed area greyed (desaturated and flattened towards mid grey), avoid cells orange at
// an opacity growing with log(1 + factor). The zone side of every boundary between kinds gets
// an outline about ui px wide in the kind's dark colour; a zone's edge at the picture's edge
// gets none.

enum ZoneClass : std::uint8_t { kNoZone = 0, kKeepOutZone = 1, kOutsideAllowed = 2, kAvoidZone = 3 };

constexpr Colour kKeepOutColour{0.55, 0.02, 0.02}, kKeepOutLine{0.33, 0.0, 0.0};
constexpr Colour kOutsideLine{0.18, 0.18, 0.18};
constexpr Colour kAvoidColour{1.0, 0.55, 0.0}, kAvoidLine{0.72, 0.33, 0.0};
constexpr double kKeepOutAlpha = 0.45, kHatchAlpha = 0.85;

/// Opacity of the orange of an avoid cell: 0.25 at factor -> 0 up to 0.7 at factor >= 10.
double avoid_alpha(double factor) {
  return 0.25 + 0.45 * std::clamp(std::log1p(std::max(0.0, factor)) / std::log1p(10.0), 0.0, 1.0);
}

Colour mix(const Colour& dst, const Colour& src, double a) {
  return {dst.r + a * (src.r - dst.r), dst.g + a * (src.g - dst.g), dst.b + a * (src.b - dst.b)};
}

/// A colour greyed as the cells outside the allowed areas are.
Colour greyed(const Colour& c) {
  const double lum = 0.3 * c.r + 0.59 * c.g + 0.11 * c.b, g = 0.35 + 0.45 * lum;
  return {g, g, g};
}

/// The zone's pixel colour over `under` at pixel (u, v) (the hatch depends on the position).
Colour zone_colour(const Colour& under, ZoneClass k, float factor, int u, int v, int hatch_period, int hatch_width) {
  switch (k) {
    case kKeepOutZone: {
      const int d = ((u - v) % hatch_period + hatch_period) % hatch_period;
      return mix(under, kKeepOutColour, d < hatch_width ? kHatchAlpha : kKeepOutAlpha);
    }
    case kOutsideAllowed: return greyed(under);
    case kAvoidZone: return mix(under, kAvoidColour, avoid_alpha(factor));
    default: return under;
  }
}

/// What the legend shows of the zones.
struct ZoneLegend {
  bool keep_out = false, outside = false, avoid = false;
  float avoid_min = 0.0f, avoid_max = 0.0f;
  int rows() const { return int{keep_out} + int{outside} + int{avoid}; }
};

ZoneClass zone_class(const ZoneMask& z, int r, int c) {
  if (z.keep_out(r, c)) return kKeepOutZone;
  if (z.has_allowed() && !z.allowed(r, c)) return kOutsideAllowed;
  if (z.avoid(r, c) > 0.0f) return kAvoidZone;
  return kNoZone;
}

/// Draws the zones into the pixels of the (opaque) terrain picture; returns the kinds drawn.
ZoneLegend draw_zones(cairo_surface_t* surface, const ElevationMap& map, const ZoneMask& zones, const View& view) {
  const auto [col_of, row_of] = cells_under_pixels(map, view);
  const int w = view.width, h = view.height;
  std::vector<std::uint8_t> cls(static_cast<std::size_t>(w) * h);
  std::vector<float> factor(zones.has_avoid() ? cls.size() : 0);
  ZoneLegend legend;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      const ZoneClass k = zone_class(zones, row_of[v], col_of[u]);
      cls[i] = k;
      if (k == kKeepOutZone) legend.keep_out = true;
      if (k == kOutsideAllowed) legend.outside = true;
      if (k == kAvoidZone) {
        const float f = zones.avoid(row_of[v], col_of[u]);
        factor[i] = f;
        legend.avoid_min = legend.avoid ? std::min(legend.avoid_min, f) : f;
        legend.avoid_max = legend.avoid ? std::max(legend.avoid_max, f) : f;
        legend.avoid = true;
      }
    }
  if (legend.rows() == 0) return legend;

  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const int line = std::max(1, static_cast<int>(std::lround(view.ui)));
  const int hatch_period = std::max(6, static_cast<int>(std::lround(10.0 * view.ui)));
  const int hatch_width = std::max(1, static_cast<int>(std::lround(2.0 * view.ui)));
  const auto differs = [&](int u, int v, std::uint8_t k) {
    for (int d = 1; d <= line; ++d) {
      if (u - d >= 0 && cls[static_cast<std::size_t>(v) * w + u - d] != k) return true;
      if (u + d < w && cls[static_cast<std::size_t>(v) * w + u + d] != k) return true;
      if (v - d >= 0 && cls[static_cast<std::size_t>(v - d) * w + u] != k) return true;
      if (v + d < h && cls[static_cast<std::size_t>(v + d) * w + u] != k) return true;
    }
    return false;
  };
  for (int v = 0; v < h; ++v) {
    auto* px = reinterpret_cast<std::uint32_t*>(data + static_cast<std::size_t>(v) * stride);
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      const auto k = static_cast<ZoneClass>(cls[i]);
      if (k == kNoZone) continue;
      Colour c;
      if (differs(u, v, k)) {
        c = k == kKeepOutZone ? kKeepOutLine : k == kOutsideAllowed ? kOutsideLine : kAvoidLine;
      } else {
        const std::uint32_t p = px[u];
        const Colour under{((p >> 16) & 0xFF) / 255.0, ((p >> 8) & 0xFF) / 255.0, (p & 0xFF) / 255.0};
        c = zone_colour(under, k, factor.empty() ? 0.0f : factor[i], u, v, hatch_period, hatch_width);
      }
      px[u] = argb(c.r, c.g, c.b);
    }
  }
  cairo_surface_mark_dirty(surface);
  return legend;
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

/// Each edge a stroke; returns the live edges with finite ends drawn.
int draw_edges(cairo_t* cr, const Graph& graph, const View& view, double w_full_red) {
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
  int drawn = 0;
  while (i < order.size()) {
    const long level = std::lround(t[order[i]] * 255.0);
    for (; i < order.size() && std::lround(t[order[i]] * 255.0) == level; ++i) {
      const Edge& e = graph.edge(order[i]);
      if (!e.alive) continue;
      const Point3 &a = graph.node(e.a).p, &b = graph.node(e.b).p;
      if (!finite_xy(a) || !finite_xy(b)) continue;
      cairo_move_to(cr, view.u(a.x), view.v(a.y));
      cairo_line_to(cr, view.u(b.x), view.v(b.y));
      ++drawn;
    }
    set_colour(cr, risk_colour(static_cast<double>(level) / 255.0));
    cairo_stroke(cr);
  }
  return drawn;
}

/// Node colours by state, in drawing order.
constexpr struct {
  NodeState state;
  Colour colour;
} kNodeStyles[] = {{NodeState::Valid, {0.05, 0.15, 0.55}},
                   {NodeState::Frontier, {1.0, 0.55, 0.0}},
                   {NodeState::Invalid, {0.0, 0.0, 0.0}}};

void draw_nodes(cairo_t* cr, const Graph& graph, const View& view) {
  const double radius = std::max(1.5, 2.0 * view.ui);
  for (const auto& style : kNodeStyles) {
    for (const Node& n : graph.nodes()) {
      if (n.state != style.state || !finite_xy(n.p)) continue;
      cairo_new_sub_path(cr);
      cairo_arc(cr, view.u(n.p.x), view.v(n.p.y), radius, 0.0, 2.0 * kPi);
    }
    set_colour(cr, style.colour);
    cairo_fill(cr);
  }
}

// ---- the graph per pixel (GraphDrawing::Pixels) ----------------------------------------------
//
// What Lines does, done in the pixels: cairo strokes the edges of one 8-bit risk level as one
// path (a 1 px line at 1200 px, round caps) and composites that path's coverage in the level's
// colour over the picture, level after level from white to red. Here the coverage of each
// level's path is gathered per pixel, then composited the same way. An edge covers a pixel by
// clamp(half width + 0.5 - distance from the pixel centre to the segment, 0, 1), the usual
// antialiasing ramp; the path's coverage (cairo: the area of the union of its edges) is the
// sum of its edges' coverages, at most 1. (The largest coverage instead leaves holes in dense
// lattices where cairo's union is solid: 17.7 against 0.3 of 255 mean difference to cairo on
// a lattice of 248,000 edges, 0.97 against 1.19 on the 400 m graph.) Nodes: discs of the same
// radius, one path per state, as in draw_nodes.

/// A coordinate [px] pulled in to +-1e7 px: ends absurdly far off the picture (a hand-made graph;
/// no map puts a node there) stay finite in floats and in the coverage arithmetic.
double clamp_px(double x) { return std::clamp(x, -1e7, 1e7); }

/// The coverage of one path (one colour) over an area of the picture, pixel by pixel, and the
/// pixels it touches.
class Coverage {
 public:
  /// For areas of at most max_w x max_h pixels.
  Coverage(int max_w, int max_h) : cover_(static_cast<std::size_t>(max_w) * max_h, 0) {}

  /// Works on the pixels [x0, x0 + w) x [y0, y0 + h) of the picture from now on (nothing may be
  /// gathered and not composited).
  void set_area(int x0, int y0, int w, int h) {
    x0_ = x0;
    y0_ = y0;
    w_ = w;
    h_ = h;
  }

  /// Adds a capsule: the segment (ax, ay)-(bx, by) [px, picture coordinates] widened by `half`
  /// on each side, where it lies in the area.
  void capsule(double ax, double ay, double bx, double by, double half) {
    ax -= x0_, bx -= x0_, ay -= y0_, by -= y0_;
    const double reach = half + 0.5, reach2 = reach * reach;
    const double full = std::max(0.0, reach - 1.0), full2 = full * full;  // coverage 1 within `full`
    // the pixels whose centres (u + 0.5, v + 0.5) can lie within `reach` of the segment (clamped
    // as doubles first: a far end must not overflow an int)
    const auto lo = [](double x, int n) { return static_cast<int>(std::clamp(std::ceil(x), 0.0, static_cast<double>(n))); };
    const auto hi = [](double x, int n) { return static_cast<int>(std::clamp(std::floor(x), -1.0, n - 1.0)); };
    const int u0 = lo(std::min(ax, bx) - reach - 0.5, w_), u1 = hi(std::max(ax, bx) + reach - 0.5, w_);
    const int v0 = lo(std::min(ay, by) - reach - 0.5, h_), v1 = hi(std::max(ay, by) + reach - 0.5, h_);
    const double dx = bx - ax, dy = by - ay, len2 = dx * dx + dy * dy;
    const double inv = len2 > 0.0 ? 1.0 / len2 : 0.0;
    for (int v = v0; v <= v1; ++v) {
      const double py = v + 0.5 - ay;
      std::uint8_t* row = cover_.data() + static_cast<std::size_t>(v) * w_;
      for (int u = u0; u <= u1; ++u) {
        const double px = u + 0.5 - ax;
        const double t = std::clamp((px * dx + py * dy) * inv, 0.0, 1.0);
        const double ex = px - t * dx, ey = py - t * dy, d2 = ex * ex + ey * ey;
        if (d2 >= reach2) continue;
        const auto q = d2 <= full2 ? std::uint8_t{255}
                                   : static_cast<std::uint8_t>((reach - std::sqrt(d2)) * 255.0 + 0.5);
        if (q == 0) continue;
        if (row[u] == 0) touched_.push_back(static_cast<std::uint32_t>(v) << 16 | static_cast<std::uint32_t>(u));
        row[u] = static_cast<std::uint8_t>(std::min(255, row[u] + q));
      }
    }
  }

  /// Composites the gathered coverage in `colour` (opaque) over the picture (premultiplied
  /// ARGB32 rows of `stride` bytes: an opaque picture stays opaque, a transparent one gets the
  /// coverage as alpha) and starts again.
  void composite(unsigned char* data, int stride, const Colour& colour) {
    const std::uint32_t sr = to_byte(colour.r), sg = to_byte(colour.g), sb = to_byte(colour.b);
    for (const std::uint32_t uv : touched_) {
      const std::uint32_t u = uv & 0xFFFF, v = uv >> 16;
      std::uint8_t& cov = cover_[static_cast<std::size_t>(v) * w_ + u];
      const std::uint32_t a = cov;
      cov = 0;
      auto* px = reinterpret_cast<std::uint32_t*>(data + static_cast<std::size_t>(y0_ + v) * stride) + (x0_ + u);
      const std::uint32_t d = *px;
      const auto mix = [a](std::uint32_t dst, std::uint32_t src) { return (dst * (255 - a) + src * a + 127) / 255; };
      *px = (mix(d >> 24, 255) << 24) | (mix((d >> 16) & 0xFF, sr) << 16) | (mix((d >> 8) & 0xFF, sg) << 8) |
            mix(d & 0xFF, sb);
    }
    touched_.clear();
  }

 private:
  int x0_ = 0, y0_ = 0, w_ = 0, h_ = 0;
  std::vector<std::uint8_t> cover_;
  std::vector<std::uint32_t> touched_;  // (v << 16) | u in the area (pictures are at most 8192 px a side)
};

/// Length on the picture of the median live edge [px] (of at most 4097 edges spread evenly over
/// the array, so the same graph always gives the same answer); 0 without live edges.
double median_edge_px(const Graph& graph, const View& view) {
  std::vector<double> len;
  const int n = graph.edge_count(), step = std::max(1, n / 4097);
  for (int e = 0; e < n; e += step) {
    const Edge& ed = graph.edge(e);
    if (!ed.alive) continue;
    const Point3 &a = graph.node(ed.a).p, &b = graph.node(ed.b).p;
    if (finite_xy(a) && finite_xy(b)) len.push_back(std::hypot(a.x - b.x, a.y - b.y) * view.scale);
  }
  if (len.empty()) return 0.0;
  std::nth_element(len.begin(), len.begin() + len.size() / 2, len.end());
  return len[len.size() / 2];
}

/// Edges per pixel; returns the live edges with finite ends drawn. progress(share of the edges).
///
/// Memory is the limit at this scale, so the order of work follows it. The picture is cut in
/// tiles (64 px, or more for pictures over 4096 px, at most 4096 tiles) whose pixels and
/// coverage stay in the cache while every level is drawn on them, one tile after the other:
/// compositing level by level over the whole picture would sweep it once per level (256 times).
/// The edges are never visited by jumping around the edge array (at 5 M edges each jump is a
/// cache and TLB miss): a scan in index order gathers the segments of a group of consecutive
/// levels (at most kGroup edges, so the extra memory stays bounded), which are then filed by
/// tile and level.
int draw_edges_as_pixels(cairo_surface_t* surface, const Graph& graph, const View& view, double w_full_red,
                         const std::function<void(double)>& progress) {
  constexpr std::size_t kGroup = std::size_t{1} << 20;
  struct Segment {
    float ax, ay, bx, by;
  };
  const int n = graph.edge_count();
  std::vector<std::uint8_t> level(n);
  std::vector<std::size_t> count(256, 0);
  for (int e = 0; e < n; ++e) {
    const Edge& ed = graph.edge(e);
    level[e] = static_cast<std::uint8_t>(std::lround(risk_fraction(ed.w, w_full_red) * 255.0));
    if (ed.alive) ++count[level[e]];
  }

  int shift = 6;
  const auto tiles_along = [&](int px) { return ((px - 1) >> shift) + 1; };
  while (tiles_along(view.width) * tiles_along(view.height) > 4096) ++shift;
  const int tile = 1 << shift, tiles_u = tiles_along(view.width), tiles_v = tiles_along(view.height);
  const std::size_t tiles = static_cast<std::size_t>(tiles_u) * tiles_v;

  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  Coverage cover(tile, tile);
  const double half = 0.5 * std::max(1.0, view.ui), reach = half + 0.5;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<Segment> segs;
  std::vector<std::uint8_t> seg_level;
  std::vector<Segment> filed;       // copies of the segments by (tile, level), read in order
  std::vector<std::uint32_t> slot;  // where each (tile, level) starts in `filed`
  std::vector<std::size_t> at(257);
  int drawn = 0;
  std::size_t done = 0;
  const std::size_t live = std::max<std::size_t>(1, graph.live_edge_count());
  for (int l0 = 0; l0 < 256;) {
    int l1 = l0 + 1;  // the group: levels [l0, l1)
    std::size_t total = count[l0];
    while (l1 < 256 && total + count[l1] <= kGroup) total += count[l1++];
    if (total == 0) {
      l0 = l1;
      continue;
    }
    // the group's segments in level order, from a scan in index order
    at[l0] = 0;
    for (int l = l0; l < l1; ++l) at[l + 1] = at[l] + count[l];
    std::vector<std::size_t> fill(at.begin() + l0, at.begin() + l1);
    segs.resize(total);
    seg_level.resize(total);
    for (int e = 0; e < n; ++e) {
      const int l = level[e];
      if (l < l0 || l >= l1) continue;
      const Edge& ed = graph.edge(e);
      if (!ed.alive) continue;
      const Point3 &a = graph.node(ed.a).p, &b = graph.node(ed.b).p;
      const std::size_t k = fill[l - l0]++;
      seg_level[k] = static_cast<std::uint8_t>(l - l0);
      const auto px = [](double x) { return static_cast<float>(clamp_px(x)); };
      if (finite_xy(a) && finite_xy(b))
        segs[k] = {px(view.u(a.x)), px(view.v(a.y)), px(view.u(b.x)), px(view.v(b.y))};
      else
        segs[k] = {nan, nan, nan, nan};
    }
    // filed by (tile, level) for every tile the segment's box reaches (a counting sort)
    const std::size_t levels = static_cast<std::size_t>(l1 - l0);
    slot.assign(tiles * levels + 1, 0);
    const auto tile_at = [&](double px, int tiles) {  // px clamped as a double first: no int overflow
      return std::clamp(static_cast<int>(std::clamp(px, 0.0, 65535.0)) >> shift, 0, tiles - 1);
    };
    const auto for_tiles = [&](const Segment& sg, auto&& f) {
      const int tu0 = tile_at(std::floor(std::min(sg.ax, sg.bx) - reach), tiles_u);
      const int tu1 = tile_at(std::ceil(std::max(sg.ax, sg.bx) + reach), tiles_u);
      const int tv0 = tile_at(std::floor(std::min(sg.ay, sg.by) - reach), tiles_v);
      const int tv1 = tile_at(std::ceil(std::max(sg.ay, sg.by) + reach), tiles_v);
      for (int tv = tv0; tv <= tv1; ++tv)
        for (int tu = tu0; tu <= tu1; ++tu) f(static_cast<std::size_t>(tv) * tiles_u + tu);
    };
    const auto usable = [&](const Segment& sg) {  // on the picture, or near enough to touch it
      return !std::isnan(sg.ax) && std::max(sg.ax, sg.bx) > -reach && std::min(sg.ax, sg.bx) < view.width + reach &&
             std::max(sg.ay, sg.by) > -reach && std::min(sg.ay, sg.by) < view.height + reach;
    };
    for (std::size_t k = 0; k < total; ++k) {
      if (std::isnan(segs[k].ax)) continue;
      ++drawn;
      if (!usable(segs[k])) continue;
      for_tiles(segs[k], [&](std::size_t t) { ++slot[t * levels + seg_level[k] + 1]; });
    }
    for (std::size_t i = 1; i < slot.size(); ++i) slot[i] += slot[i - 1];
    filed.resize(slot.back());
    {
      std::vector<std::uint32_t> next(slot.begin(), slot.end() - 1);
      for (std::size_t k = 0; k < total; ++k)
        if (usable(segs[k]))
          for_tiles(segs[k], [&](std::size_t t) { filed[next[t * levels + seg_level[k]]++] = segs[k]; });
    }
    // tile by tile, level by level
    for (std::size_t t = 0; t < tiles; ++t) {
      const int x0 = static_cast<int>(t % tiles_u) * tile, y0 = static_cast<int>(t / tiles_u) * tile;
      cover.set_area(x0, y0, std::min(tile, view.width - x0), std::min(tile, view.height - y0));
      for (std::size_t g = 0; g < levels; ++g) {
        const std::uint32_t b = slot[t * levels + g], e = slot[t * levels + g + 1];
        if (b == e) continue;
        for (std::uint32_t i = b; i < e; ++i) cover.capsule(filed[i].ax, filed[i].ay, filed[i].bx, filed[i].by, half);
        cover.composite(data, stride, risk_colour(static_cast<double>(l0 + static_cast<int>(g)) / 255.0));
      }
    }
    done += total;
    if (progress) progress(static_cast<double>(done) / static_cast<double>(live));
    l0 = l1;
  }
  cairo_surface_mark_dirty(surface);
  return drawn;
}

void draw_nodes_as_pixels(cairo_surface_t* surface, const Graph& graph, const View& view) {
  cairo_surface_flush(surface);
  unsigned char* data = cairo_image_surface_get_data(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  Coverage cover(view.width, view.height);
  cover.set_area(0, 0, view.width, view.height);
  const double radius = std::max(1.5, 2.0 * view.ui);
  for (const auto& style : kNodeStyles) {
    for (const Node& n : graph.nodes()) {
      if (n.state != style.state || !finite_xy(n.p)) continue;
      const double u = clamp_px(view.u(n.p.x)), v = clamp_px(view.v(n.p.y));
      cover.capsule(u, v, u, v, radius);  // a disc
    }
    cover.composite(data, stride, style.colour);
  }
  cairo_surface_mark_dirty(surface);
}

/// A position in pixels.
struct Pixel {
  double u = 0, v = 0;
};

/// Adds a polyline of n points to the current path: pixel_of(i) is point i's position, nullopt
/// where the line breaks. A lone point becomes a zero-length segment, which a round cap shows
/// as a dot.
template <class PixelOf>
void add_broken_polyline(cairo_t* cr, std::size_t n, const PixelOf& pixel_of) {
  bool drawing = false;
  std::optional<Pixel> next = n > 0 ? pixel_of(std::size_t{0}) : std::nullopt;
  for (std::size_t i = 0; i < n; ++i) {
    const std::optional<Pixel> p = next;
    next = i + 1 < n ? pixel_of(i + 1) : std::nullopt;
    if (!p) {
      drawing = false;
      continue;
    }
    if (!drawing) cairo_move_to(cr, p->u, p->v);
    const bool lone = !drawing && !next;
    if (drawing || lone) cairo_line_to(cr, p->u, p->v);
    drawing = true;
  }
}

/// Adds a path's polyline to the current path; non-finite points break it.
void add_polyline(cairo_t* cr, const std::vector<Point3>& points, const View& view) {
  add_broken_polyline(cr, points.size(), [&](std::size_t i) -> std::optional<Pixel> {
    const Point3& p = points[i];
    if (!finite_xy(p)) return std::nullopt;
    return Pixel{view.u(p.x), view.v(p.y)};
  });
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

/// The start and goal markers, in black and white so that no path colour and no risk colour is
/// one of them: the start a white disc in a black ring, the goal a black diamond in a white
/// outline. `u`, `v` the centre [px], `size` its radius [px].
enum class Marker { Start, Goal };

void draw_marker_at(cairo_t* cr, Marker m, double u, double v, double size, const View& view) {
  cairo_new_path(cr);
  if (m == Marker::Start) {
    cairo_arc(cr, u, v, size, 0.0, 2.0 * kPi);
    cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_set_line_width(cr, std::max(2.0, 0.45 * size));
    cairo_stroke(cr);
  } else {
    const double r = 1.25 * size;
    cairo_move_to(cr, u, v - r);
    cairo_line_to(cr, u + r, v);
    cairo_line_to(cr, u, v + r);
    cairo_line_to(cr, u - r, v);
    cairo_close_path(cr);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_fill_preserve(cr);
    cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
    cairo_set_line_width(cr, std::max(1.5, 2.0 * view.ui));
    cairo_stroke(cr);
  }
}

double marker_size(const View& view) { return std::max(5.0, 8.0 * view.ui); }

void draw_marker(cairo_t* cr, Point2 p, Marker m, const View& view) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y)) return;
  draw_marker_at(cr, m, view.u(p.x), view.v(p.y), marker_size(view), view);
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

/// "start (x, y)" in the legend.
std::string point_label(const char* what, Point2 p) {
  char text[96];
  std::snprintf(text, sizeof text, "%s (%.2f, %.2f)", what, p.x, p.y);
  return text;
}

/// Legend box in the top-left corner: a colour swatch and the label of each labelled path, then
/// the start and goal markers with their coordinates.
void draw_path_legend(cairo_t* cr, const std::vector<PathLayer>& paths, const RenderOptions& o, const ZoneLegend& zl,
                      const View& view) {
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
  std::vector<std::pair<Marker, std::string>> markers;
  if (o.start && std::isfinite(o.start->x) && std::isfinite(o.start->y)) markers.push_back({Marker::Start, point_label("start", *o.start)});
  if (o.goal && std::isfinite(o.goal->x) && std::isfinite(o.goal->y)) markers.push_back({Marker::Goal, point_label("goal", *o.goal)});
  for (const auto& [m, label] : markers) {
    text_w = std::max(text_w, text_advance(cr, label));
    ++rows;
  }
  // the zone kinds present: a swatch of the kind over a mid terrain colour
  std::vector<std::pair<ZoneClass, std::string>> zone_rows;
  if (zl.keep_out) zone_rows.push_back({kKeepOutZone, "keep-out zone"});
  if (zl.outside) zone_rows.push_back({kOutsideAllowed, "outside the allowed area"});
  if (zl.avoid) {
    char text[96];
    if (zl.avoid_min == zl.avoid_max)
      std::snprintf(text, sizeof text, "avoid zone (factor %g)", static_cast<double>(zl.avoid_max));
    else
      std::snprintf(text, sizeof text, "avoid zone (factor %g to %g)", static_cast<double>(zl.avoid_min),
                    static_cast<double>(zl.avoid_max));
    zone_rows.push_back({kAvoidZone, text});
  }
  for (const auto& [k, label] : zone_rows) {
    text_w = std::max(text_w, text_advance(cr, label));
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
  for (const auto& [m, label] : markers) {
    draw_marker_at(cr, m, x0 + pad + 0.5 * swatch, y, 0.3 * row, view);
    cairo_move_to(cr, x0 + pad + swatch + gap, y + 0.35 * font);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_show_text(cr, label.c_str());
    y += row;
  }
  const Colour ground = mix({0, 0, 0}, height_tint(0.5), 0.89);
  for (const auto& [k, label] : zone_rows) {
    const double sx = x0 + pad, sy = y - 0.3 * row, sh = 0.6 * row;
    cairo_new_path(cr);
    cairo_rectangle(cr, sx, sy, swatch, sh);
    const Colour fill = k == kKeepOutZone ? mix(ground, kKeepOutColour, kKeepOutAlpha)
                        : k == kOutsideAllowed ? greyed(ground)
                                               : mix(ground, kAvoidColour, avoid_alpha(zl.avoid_max));
    set_colour(cr, fill);
    cairo_fill_preserve(cr);
    if (k == kKeepOutZone) {  // the hatch, clipped to the swatch
      cairo_save(cr);
      cairo_clip_preserve(cr);
      cairo_new_path(cr);
      const double period = std::max(6.0, 10.0 * view.ui);
      for (double d = -sh; d < swatch; d += period) {
        cairo_move_to(cr, sx + d, sy);
        cairo_line_to(cr, sx + d + sh, sy + sh);
      }
      set_colour(cr, mix(ground, kKeepOutColour, kHatchAlpha));
      cairo_set_line_width(cr, std::max(1.0, 2.0 * view.ui) / std::sqrt(2.0) * 1.4);
      cairo_stroke(cr);
      cairo_restore(cr);
      cairo_new_path(cr);
      cairo_rectangle(cr, sx, sy, swatch, sh);
    }
    set_colour(cr, k == kKeepOutZone ? kKeepOutLine : k == kOutsideAllowed ? kOutsideLine : kAvoidLine);
    cairo_set_line_width(cr, std::max(1.0, view.ui));
    cairo_stroke(cr);
    cairo_move_to(cr, x0 + pad + swatch + gap, y + 0.35 * font);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_show_text(cr, label.c_str());
    y += row;
  }
}

/// The value of the 1-2-5 series (..., 0.5, 1, 2, 5, 10, ...) closest in ratio to `target` > 0:
/// scale bar lengths and chart tick steps.
double round_125(double target) {
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  double best = decade;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    const double len = m * decade;
    if (std::abs(std::log(len / target)) < std::abs(std::log(best / target))) best = len;
  }
  return best;
}

/// The height of the band along the bottom edge that the x axis's ticks and labels take [px].
double axis_band(const View& view) { return 6.0 * view.ui + 2.0 * view.ui + 11.0 * view.ui; }

/// Scale bar in the bottom-left corner, about a fifth of the image width long (above the x axis's
/// labels when there are axes).
void draw_scale_bar(cairo_t* cr, const View& view, bool axes) {
  const double metres = round_125(view.width / 5.0 / view.scale);
  const double len = metres * view.scale, bar_h = 6.0 * view.ui;
  const double x0 = 10.0 * view.ui, y0 = view.height - 10.0 * view.ui - bar_h - (axes ? axis_band(view) : 0.0);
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

/// The edge colours' key in the bottom-right corner: a bar over the whole range of w, [0, 1]
/// (up to w_full_red when that is more), white to red up to w_full_red and red beyond it, with
/// ticks at 0, w_full_red and 1.
void draw_risk_legend(cairo_t* cr, double w_full_red, const View& view) {
  const double font = 12.0 * view.ui, pad = 6.0 * view.ui, tick = 4.0 * view.ui;
  const double bar_w = 160.0 * view.ui, bar_h = 10.0 * view.ui, side = 1.2 * font;  // room for the end labels
  const double box_w = bar_w + 2.0 * (pad + side), box_h = 2.0 * pad + 1.3 * font + bar_h + tick + 1.3 * font;
  const double bx = view.width - 10.0 * view.ui - box_w, by = view.height - 10.0 * view.ui - box_h;
  panel(cr, bx, by, box_w, box_h, view);
  const bool graded = std::isfinite(w_full_red) && w_full_red > 0.0;
  const double w_max = graded ? std::max(1.0, w_full_red) : 1.0;
  const double t_red = graded ? w_full_red / w_max : 0.0;  // where the bar turns fully red

  select_font(cr, font, true);
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_move_to(cr, bx + pad, by + pad + font);
  cairo_show_text(cr, "edge risk w");

  const double x0 = bx + pad + side, y0 = by + pad + 1.3 * font;
  PatternPtr ramp(cairo_pattern_create_linear(x0, 0.0, x0 + bar_w, 0.0));
  cairo_pattern_add_color_stop_rgb(ramp.get(), 0.0, 1.0, t_red > 0.0 ? 1.0 : 0.0, t_red > 0.0 ? 1.0 : 0.0);
  cairo_pattern_add_color_stop_rgb(ramp.get(), t_red, 1.0, 0.0, 0.0);
  cairo_pattern_add_color_stop_rgb(ramp.get(), 1.0, 1.0, 0.0, 0.0);
  cairo_new_path(cr);
  cairo_rectangle(cr, x0, y0, bar_w, bar_h);
  cairo_set_source(cr, ramp.get());
  cairo_fill_preserve(cr);
  cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
  cairo_set_line_width(cr, std::max(1.0, 0.8 * view.ui));
  cairo_stroke(cr);

  select_font(cr, font);
  std::vector<double> ticks = {0.0, w_max};
  if (graded && w_full_red < w_max) ticks.insert(ticks.begin() + 1, w_full_red);
  for (const double w : ticks) {
    const double u = x0 + bar_w * w / w_max;
    cairo_new_path(cr);
    cairo_move_to(cr, u, y0 + bar_h);
    cairo_line_to(cr, u, y0 + bar_h + tick);
    cairo_stroke(cr);
    char text[32];
    std::snprintf(text, sizeof text, "%g", w);
    cairo_move_to(cr, u - 0.5 * text_advance(cr, text), y0 + bar_h + tick + 1.0 * font);
    cairo_show_text(cr, text);
  }
}

/// An ARGB32 image surface of w x h pixels; throws std::runtime_error when cairo cannot make it.
SurfacePtr make_surface(int w, int h, const char* who) {
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string(who) + ": cannot create the image: " +
                             cairo_status_to_string(cairo_surface_status(surface.get())));
  return surface;
}

/// Writes the surface as a PNG through an AtomicFile: a good earlier file survives any failure.
void write_png_file(cairo_surface_t* surface, const std::string& file) {
  io::AtomicFile out(file);
  struct Sink {
    io::AtomicFile* out;
    std::string error;  // the writer's IoError, kept until cairo returns (no exception crosses C)
  } sink{&out, {}};
  const cairo_status_t status = cairo_surface_write_to_png_stream(
      surface,
      [](void* closure, const unsigned char* data, unsigned int length) -> cairo_status_t {
        auto* s = static_cast<Sink*>(closure);
        try {
          s->out->write(data, length);
          return CAIRO_STATUS_SUCCESS;
        } catch (const std::exception& e) {
          s->error = e.what();
          return CAIRO_STATUS_WRITE_ERROR;
        }
      },
      &sink);
  if (!sink.error.empty()) throw io::IoError(sink.error);
  if (status != CAIRO_STATUS_SUCCESS)
    throw io::IoError("cannot write PNG '" + file + "': " + cairo_status_to_string(status));
  out.commit();
}

/// Checks that drawing succeeded and writes the surface as a PNG through an AtomicFile (a good
/// earlier file survives any failure); throws trg::io::IoError (a std::runtime_error) naming the
/// file and the reason when it cannot be written.
void write_png(cairo_surface_t* surface, cairo_t* cr, const std::string& file, const char* who) {
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string(who) + ": drawing failed: " + cairo_status_to_string(cairo_status(cr)));
  cairo_surface_flush(surface);
  try {
    write_png_file(surface, file);
  } catch (const io::IoError& e) {
    // the writer's "cannot write 'FILE': reason" as "cannot write PNG 'FILE': reason"
    const std::string prefix = "cannot write '" + file + "'", what = e.what();
    if (what.rfind(prefix, 0) == 0) throw io::IoError("cannot write PNG '" + file + "'" + what.substr(prefix.size()));
    throw;
  }
}

// ---- charts ----------------------------------------------------------------------------------
//
// Chart layout [px]: panel i takes the rows [i * H, (i + 1) * H) of the picture: a header of
// kChartHeader rows (bold title on the left, legend on the right), the plot, kChartGap empty
// rows. The chart_x_axis_px rows below the last panel hold the x tick labels and the x label.
// All plots share their left edge (after the y label and the widest y tick label of any panel)
// and right edge, so the x axis lines up.

constexpr double kChartPad = 10.0, kChartHeader = 30.0, kChartGap = 10.0, kTickLength = 4.0;
constexpr double kTitleFont = 14.0, kTickFont = 11.0, kLabelFont = 12.0;
constexpr double kSeriesWidth = 2.0, kSwatch = 22.0;
constexpr Colour kInk{0.1, 0.1, 0.1}, kFrame{0.35, 0.35, 0.35}, kGrid{0.88, 0.88, 0.88};

/// Text with its baseline at y, starting at x (align 0), centred on x (0.5) or ending at x (1).
void show_text_at(cairo_t* cr, double x, double y, const std::string& text, double align = 0.0) {
  cairo_move_to(cr, x - align * text_advance(cr, text), y);
  cairo_show_text(cr, text.c_str());
}

/// The smallest interval holding some values; empty while none was added.
struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  bool empty() const { return !(lo <= hi); }
  void add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
};

/// An axis: the range of values drawn and the tick step (ticks at the multiples of step in it).
struct Axis {
  double lo = 0.0, hi = 1.0, step = 0.2;
  /// Pixel position of value x when lo is at pixel p_lo and hi at p_hi.
  double to_px(double x, double p_lo, double p_hi) const { return p_lo + (x - lo) / (hi - lo) * (p_hi - p_lo); }
  std::vector<double> ticks() const {
    std::vector<double> t;
    const double k0 = std::ceil(lo / step - 1e-9), k1 = std::floor(hi / step + 1e-9);
    for (double k = k0; k <= k1 && t.size() < 1000; k += 1.0) t.push_back(k * step);
    return t;
  }
};

/// The x axis: exactly the range of the data (a unit around a single value, [0, 1] without
/// data), ticks about `intervals` apart.
Axis x_axis(const Range& r, double intervals) {
  Axis a;
  if (!r.empty()) {
    a.lo = r.lo;
    a.hi = r.hi;
    if (!(a.hi > a.lo)) {
      const double d = a.lo != 0.0 ? 0.05 * std::abs(a.lo) : 0.5;
      a.lo -= d;
      a.hi += d;
    }
  }
  a.step = round_125((a.hi - a.lo) / std::max(2.0, intervals));
  return a;
}

/// A y axis: the data range (with 0 when from_zero) plus 5 % headroom on the sides away from 0,
/// widened to the ticks about `intervals` apart around it.
Axis y_axis(const Range& r, bool from_zero, double intervals) {
  double lo = r.empty() ? 0.0 : r.lo, hi = r.empty() ? 1.0 : r.hi;
  if (from_zero) {
    lo = std::min(lo, 0.0);
    hi = std::max(hi, 0.0);
  }
  if (!(hi > lo)) {  // one value (0 when from_zero)
    const double d = lo != 0.0 ? 0.1 * std::abs(lo) : 1.0;
    if (!from_zero) lo -= d;
    hi += d;
  }
  const double pad = 0.05 * (hi - lo);
  if (!(from_zero && lo == 0.0)) lo -= pad;
  if (!(from_zero && hi == 0.0)) hi += pad;
  Axis a;
  a.step = round_125((hi - lo) / std::max(2.0, intervals));
  a.lo = std::floor(lo / a.step + 1e-9) * a.step;
  a.hi = std::ceil(hi / a.step - 1e-9) * a.step;
  return a;
}

/// A tick value written with as many decimals as the step needs ("%g" for huge or tiny ones).
std::string tick_label(double v, double step) {
  if (std::abs(v) < 1e-9 * step) v = 0.0;  // no "-0"
  char text[64];
  if (std::max(std::abs(v), step) >= 1e7 || step < 1e-6) {
    std::snprintf(text, sizeof text, "%g", v);
  } else {
    const int decimals = std::clamp(-static_cast<int>(std::floor(std::log10(step) + 1e-9)), 0, 6);
    std::snprintf(text, sizeof text, "%.*f", decimals, v);
  }
  return text;
}

/// The plot area of a panel, in whole pixels: columns [left, right), rows [top, bottom).
struct PlotBox {
  double left = 0, top = 0, right = 0, bottom = 0;
};

void draw_chart_panel(cairo_t* cr, const Panel& spec, const Axis& xa, const Axis& ya, const PlotBox& b,
                      double panel_top, bool x_tick_labels) {
  const auto u_of = [&](double x) { return xa.to_px(x, b.left, b.right); };
  const auto v_of = [&](double y) { return ya.to_px(y, b.bottom, b.top); };
  // 1 px lines on pixel centres, the outermost ones on the frame
  const auto crisp_u = [&](double x) { return std::clamp(std::floor(u_of(x)) + 0.5, b.left + 0.5, b.right - 0.5); };
  const auto crisp_v = [&](double y) { return std::clamp(std::floor(v_of(y)) + 0.5, b.top + 0.5, b.bottom - 0.5); };
  const std::vector<double> xt = xa.ticks(), yt = ya.ticks();

  // grid, frame, tick marks
  cairo_set_line_width(cr, 1.0);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_new_path(cr);
  for (double x : xt) {
    cairo_move_to(cr, crisp_u(x), b.top);
    cairo_line_to(cr, crisp_u(x), b.bottom);
  }
  for (double y : yt) {
    cairo_move_to(cr, b.left, crisp_v(y));
    cairo_line_to(cr, b.right, crisp_v(y));
  }
  set_colour(cr, kGrid);
  cairo_stroke(cr);
  cairo_rectangle(cr, b.left + 0.5, b.top + 0.5, b.right - b.left - 1.0, b.bottom - b.top - 1.0);
  for (double x : xt) {
    cairo_move_to(cr, crisp_u(x), b.bottom);
    cairo_line_to(cr, crisp_u(x), b.bottom + kTickLength);
  }
  for (double y : yt) {
    cairo_move_to(cr, b.left - kTickLength, crisp_v(y));
    cairo_line_to(cr, b.left, crisp_v(y));
  }
  set_colour(cr, kFrame);
  cairo_stroke(cr);

  // the series, over the frame so that a line on an axis stays visible
  cairo_save(cr);
  const double m = 0.5 * kSeriesWidth;
  cairo_rectangle(cr, b.left - m, b.top - m, b.right - b.left + 2.0 * m, b.bottom - b.top + 2.0 * m);
  cairo_clip(cr);
  cairo_set_line_width(cr, kSeriesWidth);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (const Series& s : spec.series) {
    cairo_new_path(cr);
    add_broken_polyline(cr, s.x.size(), [&](std::size_t i) -> std::optional<Pixel> {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) return std::nullopt;
      return Pixel{u_of(s.x[i]), v_of(s.y[i])};
    });
    set_colour(cr, s.colour);
    cairo_stroke(cr);
  }
  cairo_restore(cr);

  // tick labels
  select_font(cr, kTickFont);
  set_colour(cr, kInk);
  for (double y : yt)
    show_text_at(cr, b.left - kTickLength - 3.0, crisp_v(y) + 0.35 * kTickFont, tick_label(y, ya.step), 1.0);
  if (x_tick_labels)
    for (double x : xt)
      show_text_at(cr, crisp_u(x), b.bottom + kTickLength + 3.0 + 0.8 * kTickFont, tick_label(x, xa.step), 0.5);

  // y label, turned to read upwards, centred on the plot
  if (!spec.y_label.empty()) {
    select_font(cr, kLabelFont);
    cairo_save(cr);
    cairo_translate(cr, kChartPad + kLabelFont, 0.5 * (b.top + b.bottom));
    cairo_rotate(cr, -0.5 * kPi);
    show_text_at(cr, 0.0, 0.0, spec.y_label, 0.5);
    cairo_restore(cr);
  }

  // header: title on the left, legend (labelled series) on the right of the same row, or in a
  // box in the plot's top-right corner when the row is too narrow for both
  const double header_mid = panel_top + 0.5 * kChartHeader + 2.0;
  select_font(cr, kTitleFont, true);
  set_colour(cr, kInk);
  show_text_at(cr, b.left, header_mid + 0.35 * kTitleFont, spec.title);
  const double title_w = spec.title.empty() ? 0.0 : text_advance(cr, spec.title) + 24.0;

  select_font(cr, kLabelFont);
  constexpr double swatch_gap = 5.0, entry_gap = 16.0;
  std::vector<const Series*> labelled;
  double row_w = 0.0, widest = 0.0;
  for (const Series& s : spec.series) {
    if (s.label.empty()) continue;
    labelled.push_back(&s);
    const double w = kSwatch + swatch_gap + text_advance(cr, s.label);
    row_w += (row_w > 0.0 ? entry_gap : 0.0) + w;
    widest = std::max(widest, w);
  }
  if (labelled.empty()) return;
  const auto entry = [&](const Series& s, double x, double y_mid) {
    cairo_new_path(cr);
    cairo_move_to(cr, x, y_mid);
    cairo_line_to(cr, x + kSwatch, y_mid);
    set_colour(cr, s.colour);
    cairo_set_line_width(cr, kSeriesWidth + 1.0);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    cairo_stroke(cr);
    set_colour(cr, kInk);
    show_text_at(cr, x + kSwatch + swatch_gap, y_mid + 0.35 * kLabelFont, s.label);
  };
  if (b.left + title_w + row_w <= b.right) {
    double x = b.right - row_w;
    for (const Series* s : labelled) {
      entry(*s, x, header_mid);
      x += kSwatch + swatch_gap + text_advance(cr, s->label) + entry_gap;
    }
    return;
  }
  const double pad = 6.0, row = 1.5 * kLabelFont;
  const double w = std::ceil(2.0 * pad + widest), h = std::ceil(2.0 * pad + labelled.size() * row);
  const double x0 = b.right - 8.0 - w + 0.5, y0 = b.top + 8.0 + 0.5;
  View unit;  // decorations at their 1:1 size
  panel(cr, x0, y0, w, h, unit);
  for (std::size_t i = 0; i < labelled.size(); ++i) entry(*labelled[i], x0 + pad, y0 + pad + (i + 0.5) * row);
}
}  // namespace

/// Axes along the bottom (x) and left (y) edges: ticks every 1, 2 or 5 x 10^k m (about six
/// across the longer side) and their coordinates in metres, in the map's frame.
void draw_axes(cairo_t* cr, const ElevationMap& map, const View& view) {
  const double step = round_125(std::max(map.x_max() - map.x_min(), map.y_max() - map.y_min()) / 6.0);
  const double font = 11.0 * view.ui, tick = 6.0 * view.ui, gap = 2.0 * view.ui;
  select_font(cr, font);
  cairo_set_line_width(cr, std::max(1.0, view.ui));
  const auto tick_line = [&](double u0, double v0, double u1, double v1) {
    cairo_new_path(cr);
    cairo_move_to(cr, u0, v0);
    cairo_line_to(cr, u1, v1);
    cairo_set_source_rgba(cr, 1.0, 1.0, 1.0, 0.9);
    cairo_set_line_width(cr, std::max(1.0, view.ui) + 2.0 * view.ui);
    cairo_stroke_preserve(cr);
    cairo_set_source_rgb(cr, 0.0, 0.0, 0.0);
    cairo_set_line_width(cr, std::max(1.0, view.ui));
    cairo_stroke(cr);
  };
  const double h = view.height, w = view.width;
  const auto crisp = [](double p) { return std::floor(p) + 0.5; };  // a 1 px line on one pixel column / row
  for (double x = std::ceil(map.x_min() / step - 1e-9) * step; x <= map.x_max() + 1e-9 * step; x += step) {
    const double u = crisp(view.u(x));
    const std::string text = tick_label(x, step) + " m";
    const double tw = text_advance(cr, text);
    if (u - 0.5 * tw < 2.0 || u + 0.5 * tw > w - 2.0) continue;  // no label cut by the picture's edge
    tick_line(u, h, u, h - tick);
    halo_text(cr, u - 0.5 * tw, h - tick - gap, text, view);
  }
  for (double y = std::ceil(map.y_min() / step - 1e-9) * step; y <= map.y_max() + 1e-9 * step; y += step) {
    const double v = crisp(view.v(y));
    if (v - 0.5 * font < 2.0 || v + 0.5 * font > h - axis_band(view)) continue;  // clear of the x axis
    tick_line(0.0, v, tick, v);
    halo_text(cr, tick + gap, v + 0.35 * font, tick_label(y, step) + " m", view);
  }
}

RenderInfo render_png(const std::string& file, const ElevationMap& map, const Graph* graph,
                      const std::vector<PathLayer>& paths, const RenderOptions& options) {
  if (map.empty()) throw std::invalid_argument("render_png: the elevation map is empty");
  if (options.max_side_px < 16 || options.max_side_px > 8192)
    throw std::invalid_argument("render_png: max_side_px must be in [16, 8192], got " +
                                std::to_string(options.max_side_px));
  if (options.zones != nullptr && !options.zones->empty() && !options.zones->fits(map))
    throw std::invalid_argument("render_png: the zones lie on another grid than the map's (" +
                                std::to_string(options.zones->rows()) + " x " + std::to_string(options.zones->cols()) +
                                " cells, the map " + std::to_string(map.rows()) + " x " + std::to_string(map.cols()) + ")");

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

  RenderInfo info;
  info.width = view.width;
  info.height = view.height;
  // progress: terrain 0-30 %, graph 30-80 %, the rest and the PNG 80-100 %
  const auto report = [&](double x) {
    if (options.progress) options.progress(x);
  };
  const bool edges = graph != nullptr && options.draw_edges;
  if (graph != nullptr) {
    info.median_edge_px = median_edge_px(*graph, view);
    info.graph_as_pixels = options.graph_drawing == GraphDrawing::Pixels ||
                           (options.graph_drawing == GraphDrawing::Automatic &&
                            ((graph->live_edge_count() > 0 && info.median_edge_px < 2.0) || graph->live_edge_count() > 200000));
  }

  SurfacePtr surface = make_surface(view.width, view.height, "render_png");
  std::function<void(double)> terrain_progress;
  if (options.progress) terrain_progress = [&](double x) { report(0.3 * x); };
  draw_terrain(surface.get(), map, view, terrain_progress);
  ZoneLegend zone_legend;
  if (options.zones != nullptr && !options.zones->empty()) zone_legend = draw_zones(surface.get(), map, *options.zones, view);
  info.zone_legend_rows = zone_legend.rows();
  report(0.3);

  if (info.graph_as_pixels) {
    if (edges)
      info.edges_drawn = draw_edges_as_pixels(surface.get(), *graph, view, options.w_full_red,
                                              [&](double x) { report(0.3 + 0.4 * x); });
    if (options.draw_nodes) draw_nodes_as_pixels(surface.get(), *graph, view);
  }
  ContextPtr context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  if (!info.graph_as_pixels) {
    if (edges) info.edges_drawn = draw_edges(cr, *graph, view, options.w_full_red);
    if (graph != nullptr && options.draw_nodes) draw_nodes(cr, *graph, view);
  }
  report(0.8);
  for (const PathLayer& layer : paths) draw_path(cr, layer, view);
  if (options.start) draw_marker(cr, *options.start, Marker::Start, view);
  if (options.goal) draw_marker(cr, *options.goal, Marker::Goal, view);

  if (options.axes) draw_axes(cr, map, view);
  if (!options.title.empty()) draw_title(cr, options.title, view);
  draw_path_legend(cr, paths, options, zone_legend, view);
  draw_scale_bar(cr, view, options.axes);
  if (edges) draw_risk_legend(cr, options.w_full_red, view);

  write_png(surface.get(), cr, file, "render_png");
  report(1.0);
  return info;
}

std::string graph_tile_png(const Graph& graph, const Box& box, int width, int height, const TileOptions& options,
                           TileInfo* info) {
  if (!std::isfinite(box.x0) || !std::isfinite(box.y0) || !std::isfinite(box.x1) || !std::isfinite(box.y1) ||
      !(box.x1 - box.x0 >= 1e-6) || !(box.y1 - box.y0 >= 1e-6) || !(box.x1 - box.x0 <= 1e9) || !(box.y1 - box.y0 <= 1e9))
    throw std::invalid_argument("graph_tile_png: the box must be finite, 1e-6 m to 1e9 m a side, with x0 < x1 and y0 < y1");
  if (width < 1 || width > 4096 || height < 1 || height > 4096)
    throw std::invalid_argument("graph_tile_png: the size must be 1 to 4096 px a side, got " + std::to_string(width) +
                                " x " + std::to_string(height));
  if (!(options.line_px > 0.0 && options.line_px <= 64.0) || !(options.max_edge_m >= 0.0 && options.max_edge_m <= 1e6))
    throw std::invalid_argument("graph_tile_png: line_px must be in (0, 64] and max_edge_m in [0, 1e6]");
  const double sx = width / (box.x1 - box.x0), sy = height / (box.y1 - box.y0);  // px per metre
  const auto u = [&](double x) { return clamp_px((x - box.x0) * sx); };
  const auto v = [&](double y) { return clamp_px((box.y1 - y) * sy); };

  // the live edges of the nodes near the box, each once (from its end a, or from b when a is
  // not near the box), then by risk level (a counting sort)
  TileInfo got;
  std::vector<int> found;
  std::vector<std::uint8_t> found_level;
  std::vector<std::size_t> at(257, 0);
  const double m = options.max_edge_m;
  const Box near{box.x0 - m, box.y0 - m, box.x1 + m, box.y1 + m};
  graph.for_each_node_in_box(near.x0, near.y0, near.x1, near.y1, [&](int n) {
    ++got.nodes_looked;
    graph.for_each_edge(n, [&](int e, int) {
      const Edge& ed = graph.edge(e);
      const Point3 &a = graph.node(ed.a).p, &b = graph.node(ed.b).p;
      if (ed.a != n && near.contains({a.x, a.y})) return;  // drawn from a
      if (!finite_xy(a) || !finite_xy(b)) return;
      const auto level = static_cast<std::uint8_t>(std::lround(risk_fraction(ed.w, options.w_full_red) * 255.0));
      found.push_back(e);
      found_level.push_back(level);
      ++at[level + 1];
    });
  });
  for (int l = 0; l < 256; ++l) at[l + 1] += at[l];
  std::vector<int> edges(found.size());
  {
    std::vector<std::size_t> next(at.begin(), at.end() - 1);
    for (std::size_t k = 0; k < found.size(); ++k) edges[next[found_level[k]]++] = found[k];
  }
  got.edges_drawn = static_cast<int>(edges.size());

  SurfacePtr surface = make_surface(width, height, "graph_tile_png");  // transparent
  cairo_surface_flush(surface.get());
  unsigned char* data = cairo_image_surface_get_data(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  Coverage cover(width, height);
  cover.set_area(0, 0, width, height);
  const double half = 0.5 * options.line_px;
  for (int l = 0; l < 256; ++l) {
    if (at[l] == at[l + 1]) continue;
    for (std::size_t i = at[l]; i < at[l + 1]; ++i) {
      const Edge& ed = graph.edge(edges[i]);
      const Point3 &a = graph.node(ed.a).p, &b = graph.node(ed.b).p;
      cover.capsule(u(a.x), v(a.y), u(b.x), v(b.y), half);
    }
    cover.composite(data, stride, risk_colour(l / 255.0));
  }
  cairo_surface_mark_dirty(surface.get());
  if (info) *info = got;

  std::string png;
  const cairo_status_t status = cairo_surface_write_to_png_stream(
      surface.get(),
      [](void* closure, const unsigned char* bytes, unsigned int length) -> cairo_status_t {
        static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(bytes), length);
        return CAIRO_STATUS_SUCCESS;
      },
      &png);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("graph_tile_png: cannot encode the PNG: ") + cairo_status_to_string(status));
  return png;
}

void render_chart_png(const std::string& file, const std::vector<Panel>& panels, const std::string& x_label,
                      int width_px, int panel_height_px) {
  const char* who = "render_chart_png";
  if (panels.empty()) throw std::invalid_argument("render_chart_png: no panels");
  if (width_px < 300 || width_px > 20000)
    throw std::invalid_argument("render_chart_png: width_px must be in [300, 20000], got " + std::to_string(width_px));
  if (panel_height_px < 100 || panel_height_px > 20000)
    throw std::invalid_argument("render_chart_png: panel_height_px must be in [100, 20000], got " +
                                std::to_string(panel_height_px));
  const long long n = static_cast<long long>(panels.size());
  const long long height = n * panel_height_px + chart_x_axis_px;
  if (height > 32767)
    throw std::invalid_argument("render_chart_png: " + std::to_string(n) + " panels of " + std::to_string(panel_height_px) +
                                " px make a picture " + std::to_string(height) + " px high (at most 32767)");

  Range xr;
  std::vector<Range> yr(panels.size());
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const Panel& p = panels[i];
    const std::string name = "panel " + std::to_string(i) + (p.title.empty() ? "" : " '" + p.title + "'");
    if (p.series.empty()) throw std::invalid_argument("render_chart_png: " + name + " has no series");
    for (std::size_t k = 0; k < p.series.size(); ++k) {
      const Series& s = p.series[k];
      if (s.x.size() != s.y.size())
        throw std::invalid_argument("render_chart_png: series " + std::to_string(k) +
                                    (s.label.empty() ? "" : " '" + s.label + "'") + " of " + name + " has " +
                                    std::to_string(s.x.size()) + " x and " + std::to_string(s.y.size()) + " y values");
      for (std::size_t j = 0; j < s.x.size(); ++j)
        if (std::isfinite(s.x[j]) && std::isfinite(s.y[j])) {
          xr.add(s.x[j]);
          yr[i].add(s.y[j]);
        }
    }
  }

  const double H = panel_height_px, plot_h = H - kChartHeader - kChartGap;
  std::vector<Axis> ya;
  for (std::size_t i = 0; i < panels.size(); ++i) ya.push_back(y_axis(yr[i], panels[i].y_from_zero, plot_h / 45.0));

  SurfacePtr surface = make_surface(width_px, static_cast<int>(height), who);
  ContextPtr context(cairo_create(surface.get()));
  cairo_t* cr = context.get();
  cairo_set_source_rgb(cr, 1.0, 1.0, 1.0);
  cairo_paint(cr);

  // left of the plots: the y label, the widest y tick label of any panel, the tick marks
  select_font(cr, kTickFont);
  double tick_w = 0.0;
  for (const Axis& a : ya)
    for (double t : a.ticks()) tick_w = std::max(tick_w, text_advance(cr, tick_label(t, a.step)));
  const double left = std::ceil(kChartPad + kLabelFont + 8.0 + tick_w + 3.0 + kTickLength);
  const double right = width_px - 2.0 * kChartPad;
  const Axis xa = x_axis(xr, (right - left) / 100.0);

  for (std::size_t i = 0; i < panels.size(); ++i) {
    const double top = static_cast<double>(i) * H;
    const PlotBox box{left, top + kChartHeader, right, top + H - kChartGap};
    draw_chart_panel(cr, panels[i], xa, ya[i], box, top, i + 1 == panels.size());
  }
  select_font(cr, kLabelFont);
  set_colour(cr, kInk);
  show_text_at(cr, 0.5 * (left + right), static_cast<double>(n) * H + chart_x_axis_px - 10.0, x_label, 0.5);

  write_png(surface.get(), cr, file, who);
}

}  // namespace trg::render
