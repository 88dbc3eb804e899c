// Elevation maps from in-memory point clouds: binning, the ground points of each cell (all of
// them, or those a progressive morphological filter keeps), a low quantile per cell, hole
// filling. No PCL here (file loading is in pointcloud_pcl.cpp), so bindings and ROS nodes can
// use it.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <limits>
#include <new>
#include <sstream>
#include <vector>

#include "trg/pointcloud.hpp"

namespace trg::io {

namespace {

std::string fmt_num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// A count of cells: all digits up to 1e15, then scientific.
std::string fmt_count(double v) {
  std::ostringstream s;
  if (v < 1e15) s << std::fixed << std::setprecision(0);
  s << v;
  return s.str();
}

void validate(const PointCloudOptions& o) {  // check_point_cloud_options()
  if (!(std::isfinite(o.resolution) && o.resolution > 0.0))
    throw PointCloudOptionError("resolution", "point cloud: resolution must be a positive number of metres (got " + fmt_num(o.resolution) + ")");
  if (o.ground_method != GroundMethod::Quantile && o.ground_method != GroundMethod::Morphological)
    throw PointCloudOptionError("ground_method", "point cloud: ground_method must be Quantile or Morphological (got " +
                  std::to_string(static_cast<int>(o.ground_method)) + ")");
  if (o.min_points < 0)
    throw PointCloudOptionError("min_points", "point cloud: min_points must be 0 (follow the cloud's density) or a number of points (got " +
                  std::to_string(o.min_points) + ")");
  if (!(o.ground_quantile >= 0.0 && o.ground_quantile <= 1.0))
    throw PointCloudOptionError("ground_quantile", "point cloud: ground_quantile must be in [0, 1] (got " + fmt_num(o.ground_quantile) + ")");
  if (o.fill_holes < 0)
    throw PointCloudOptionError("fill_holes", "point cloud: fill_holes must be 0 (off) or a number of cells (got " + std::to_string(o.fill_holes) + ")");
  if (!(o.max_cells_per_point >= 0.0))  // NaN too; +inf is "no such check" as 0 is
    throw PointCloudOptionError("max_cells_per_point", "point cloud: max_cells_per_point must be 0 (no check) or a positive number (got " +
                  fmt_num(o.max_cells_per_point) + ")");
  // the filter's fields are checked for either method: a wrong value must not pass unseen
  const MorphologicalFilterOptions& f = o.morphological;
  if (!(std::isfinite(f.max_window) && f.max_window > 0.0))
    throw PointCloudOptionError("morphological.max_window", "point cloud: morphological.max_window must be a positive number of metres (got " +
                  fmt_num(f.max_window) + ")");
  if (!(std::isfinite(f.slope) && f.slope >= 0.0))
    throw PointCloudOptionError("morphological.slope", "point cloud: morphological.slope must be a finite rise over run >= 0 (got " + fmt_num(f.slope) + ")");
  // > 0: a point is ground when it lies less than the threshold above the opened surface, and
  // the lowest point of a cell lies 0 above it at best
  if (!(std::isfinite(f.initial_distance) && f.initial_distance > 0.0))
    throw PointCloudOptionError("morphological.initial_distance", "point cloud: morphological.initial_distance must be a positive height in metres (got " +
                  fmt_num(f.initial_distance) + ")");
  if (!(std::isfinite(f.max_distance) && f.max_distance >= f.initial_distance))
    throw PointCloudOptionError("morphological.max_distance", "point cloud: morphological.max_distance must be finite and at least initial_distance = " +
                  fmt_num(f.initial_distance) + " m (got " + fmt_num(f.max_distance) + ")");
  if (o.bounds) {
    const Box& b = *o.bounds;
    if (!(std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) && std::isfinite(b.y1)) || b.x1 < b.x0 ||
        b.y1 < b.y0)
      throw PointCloudOptionError("bounds", "point cloud: bounds must be finite with x0 <= x1 and y0 <= y1");
  }
}

// Fills the unknown 8-connected regions of at most max_size x max_size cells that do not touch
// the map's edge, by onion peeling from their known neighbours.
void fill_small_holes(ElevationMap& m, int max_size) {
  const int rows = m.rows(), cols = m.cols();
  const std::size_t cells = static_cast<std::size_t>(rows) * cols;
  std::vector<float>& h = m.heights();
  std::vector<std::uint8_t> seen(cells, 0);
  std::vector<std::size_t> region, stack, ready;
  std::vector<float> values;
  for (std::size_t start = 0; start < cells; ++start) {
    if (seen[start] || !std::isnan(h[start])) continue;
    // collect the region
    region.clear();
    stack.assign(1, start);
    seen[start] = 1;
    int r0 = rows, r1 = -1, c0 = cols, c1 = -1;
    bool edge = false;
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      region.push_back(i);
      const int r = static_cast<int>(i / cols), c = static_cast<int>(i % cols);
      r0 = std::min(r0, r), r1 = std::max(r1, r), c0 = std::min(c0, c), c1 = std::max(c1, c);
      if (r == 0 || c == 0 || r == rows - 1 || c == cols - 1) edge = true;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if (rr < 0 || cc < 0 || rr >= rows || cc >= cols) continue;
          const std::size_t j = static_cast<std::size_t>(rr) * cols + cc;
          if (!seen[j] && std::isnan(h[j])) {
            seen[j] = 1;
            stack.push_back(j);
          }
        }
    }
    if (edge || r1 - r0 + 1 > max_size || c1 - c0 + 1 > max_size) continue;
    // onion peeling: every pass fills the cells that have a known 8-neighbour with the mean of
    // those neighbours (as they were before the pass, so the result does not depend on order)
    std::size_t left = region.size();
    while (left > 0) {
      ready.clear();
      values.clear();
      for (const std::size_t i : region) {
        if (!std::isnan(h[i])) continue;
        const int r = static_cast<int>(i / cols), c = static_cast<int>(i % cols);
        double sum = 0.0;
        int n = 0;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const float v = h[static_cast<std::size_t>(r + dr) * cols + (c + dc)];  // never off the map
            if (!std::isnan(v)) sum += v, ++n;
          }
        if (n > 0) {
          ready.push_back(i);
          values.push_back(static_cast<float>(sum / n));
        }
      }
      if (ready.empty()) break;  // cannot happen: the region is surrounded by known cells
      for (std::size_t k = 0; k < ready.size(); ++k) h[ready[k]] = values[k];
      left -= ready.size();
    }
  }
}

// A z the map can hold: finite as a float (heights are floats; a finite double beyond float's
// range would become an infinite height).
bool fits_float(double z) { return std::abs(z) <= std::numeric_limits<float>::max(); }

// --- the progressive morphological filter ---------------------------------------------------

constexpr float kInf = std::numeric_limits<float>::infinity();

// out[i] = op over in[i - h .. i + h] of a row of n values, values off the row counting as `pad`
// (van Herk / Gil-Werman: prefix and suffix extremes within blocks of w = 2h + 1 values, so three
// comparisons per value whatever the window). g and s are scratch.
template <class Op>
void running_extreme(const float* in, float* out, int n, int h, float pad, Op op, std::vector<float>& g,
                     std::vector<float>& s) {
  h = std::min(h, n - 1);  // a window past both ends of the row gives the same
  const int w = 2 * h + 1, len = n + 2 * h;
  g.resize(len);
  s.resize(len);
  const auto at = [&](int j) { return j < h || j >= h + n ? pad : in[j - h]; };
  for (int j = 0, k = 0; j < len; ++j, k = k + 1 == w ? 0 : k + 1) g[j] = k == 0 ? at(j) : op(g[j - 1], at(j));
  for (int j = len - 1; j >= 0; --j) s[j] = (j == len - 1 || (j + 1) % w == 0) ? at(j) : op(s[j + 1], at(j));
  // the window of i is [i, i + 2h] in padded indices: one block, or the end of one and the start of the next
  for (int i = 0; i < n; ++i) out[i] = op(s[i], g[i + 2 * h]);
}

// b = a transposed (a is rows x cols), in tiles that stay in cache.
void transpose(const std::vector<float>& a, std::vector<float>& b, int rows, int cols) {
  b.resize(a.size());
  constexpr int T = 32;
  for (int r0 = 0; r0 < rows; r0 += T)
    for (int c0 = 0; c0 < cols; c0 += T)
      for (int r = r0; r < std::min(rows, r0 + T); ++r)
        for (int c = c0; c < std::min(cols, c0 + T); ++c)
          b[static_cast<std::size_t>(c) * rows + r] = a[static_cast<std::size_t>(r) * cols + c];
}

// The extreme (op) over the (2h + 1) x (2h + 1) square around every cell of a (rows x cols), in
// place: along the rows, then along the columns of the transpose. t is scratch.
template <class Op>
void square_extreme(std::vector<float>& a, int rows, int cols, int h, float pad, Op op, std::vector<float>& t) {
  std::vector<float> row, g, s;
  const auto pass = [&](std::vector<float>& m, int n_rows, int n_cols) {
    row.resize(n_cols);
    for (int r = 0; r < n_rows; ++r) {
      float* p = m.data() + static_cast<std::size_t>(r) * n_cols;
      running_extreme(p, row.data(), n_cols, h, pad, op, g, s);
      std::copy(row.begin(), row.end(), p);
    }
  };
  pass(a, rows, cols);
  transpose(a, t, rows, cols);
  pass(t, cols, rows);
  transpose(t, a, cols, rows);
}

// The morphological opening of a grid with NaN = no data (ignored): erosion (min, a window
// without data stays without) then dilation (max). Cells without data near data get a value.
void open_grid(std::vector<float>& a, int rows, int cols, int h, std::vector<float>& t) {
  const auto min_op = [](float x, float y) { return std::min(x, y); };
  const auto max_op = [](float x, float y) { return std::max(x, y); };
  for (float& v : a)
    if (std::isnan(v)) v = kInf;
  square_extreme(a, rows, cols, h, kInf, min_op, t);
  for (float& v : a)
    if (v == kInf) v = -kInf;
  square_extreme(a, rows, cols, h, -kInf, max_op, t);
  for (float& v : a)
    if (v == -kInf) v = std::numeric_limits<float>::quiet_NaN();
}

// Per cell the height below which a point is ground: the least over the filter's rounds of the
// opened surface plus the round's threshold (+inf where no round judged the cell). `lowest` is
// the per-cell minimum (NaN for cells without points).
//
// The rounds run on the grid padded by P cells without data on every side, P the largest
// half-width (so the ring beyond the map is what a hole inside it is: cells without points that
// take eroded values from the data next to them). Clipping the windows at the map's border
// instead (PCL's grid, Zhang et al.) cuts every slope that rises towards the border by up to
// slope x half-width, so that the uphill border of a steep map loses its ground. P is halved
// while the padded grid would hold more than 4 x the cells + 4 M (windows wider than the map).
std::vector<float> ground_ceiling(const std::vector<float>& lowest, int rows, int cols, double res,
                                  const MorphologicalFilterOptions& f) {
  const double max_cells = std::max(3.0, f.max_window / res);
  const int whole = std::max(rows, cols);  // a half-width reaching this covers the map
  std::vector<int> half;                   // 1, 2, 4, ...: windows 3, 5, 9, 17, ... cells
  for (int k = 0; k <= 30; ++k) {
    const int h = 1 << k;
    if (k > 0 && 2 * h + 1 > max_cells) break;
    half.push_back(h);
    if (h >= whole) break;  // the window already covers the map: more rounds change nothing
  }
  const double cells = static_cast<double>(rows) * cols;
  int pad = std::min(half.back(), whole);
  while (pad > 0 && (rows + 2.0 * pad) * (cols + 2.0 * pad) > 4.0 * cells + 4e6) pad /= 2;
  const int prow = rows + 2 * pad, pcol = cols + 2 * pad;
  std::vector<float> surface(static_cast<std::size_t>(prow) * pcol, std::numeric_limits<float>::quiet_NaN()), t;
  for (int r = 0; r < rows; ++r)
    std::copy_n(lowest.data() + static_cast<std::size_t>(r) * cols, cols,
                surface.data() + static_cast<std::size_t>(r + pad) * pcol + pad);
  std::vector<float> ceiling(lowest.size(), kInf);
  int previous_w = 0;
  for (std::size_t k = 0; k < half.size(); ++k) {
    const int w = 2 * half[k] + 1;
    const double dh =
        k == 0 ? f.initial_distance : std::min(f.max_distance, f.slope * (w - previous_w) * res + f.initial_distance);
    open_grid(surface, prow, pcol, half[k], t);  // the next round opens this round's surface
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const float v = surface[static_cast<std::size_t>(r + pad) * pcol + pad + c];
        float& top = ceiling[static_cast<std::size_t>(r) * cols + c];
        if (!std::isnan(v)) top = std::min(top, static_cast<float>(v + dh));
      }
    previous_w = w;
  }
  return ceiling;
}

// The `q` quantile of the n values at b by linear interpolation between order statistics
// (reorders them).
float quantile_in_place(float* b, std::size_t n, double q) {
  float* e = b + n;
  const double pos = q * static_cast<double>(n - 1);
  const std::size_t k = std::min(static_cast<std::size_t>(pos), n - 1);
  const double f = pos - static_cast<double>(k);
  std::nth_element(b, b + k, e);
  double v = b[k];
  if (f > 0.0 && k + 1 < n) v += f * (static_cast<double>(*std::min_element(b + k + 1, e)) - v);
  return static_cast<float>(v);
}

// The value of rank r (0-based) among the counts described by a histogram (hist[v] = how many
// cells have v points; the last bin holds all larger counts, whose exact values are in `big`).
double count_of_rank(const std::vector<std::size_t>& hist, std::vector<std::uint32_t>& big, std::size_t r) {
  std::size_t seen = 0;
  for (std::size_t v = 1; v + 1 < hist.size(); ++v) {
    if (r < seen + hist[v]) return static_cast<double>(v);
    seen += hist[v];
  }
  std::nth_element(big.begin(), big.begin() + static_cast<std::ptrdiff_t>(r - seen), big.end());
  return big[r - seen];
}

// The work for any point source: get(i, x, y, z) reads point i.
template <class Get>
ElevationMap from_points(std::size_t n, const PointCloudOptions& o, PointCloudInfo* info, std::vector<std::uint8_t>* is_ground,
                         Get get) {
  validate(o);
  if (n == 0) throw IoError("point cloud: no points");
  const double res = o.resolution;

  // pass 1: the extent
  double lo_x = std::numeric_limits<double>::infinity(), lo_y = lo_x, hi_x = -lo_x, hi_y = -lo_x;
  std::size_t finite = 0, inside = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double x, y, z;
    get(i, x, y, z);
    if (!(std::isfinite(x) && std::isfinite(y) && fits_float(z))) continue;
    ++finite;
    if (o.bounds && !o.bounds->contains({x, y})) continue;
    ++inside;
    lo_x = std::min(lo_x, x), hi_x = std::max(hi_x, x), lo_y = std::min(lo_y, y), hi_y = std::max(hi_y, y);
  }
  if (finite == 0)
    throw IoError("point cloud: all " + std::to_string(n) + " points have non-finite (NaN or inf) coordinates or a z beyond float range");
  if (inside == 0)
    throw IoError("point cloud: none of the " + std::to_string(finite) + " points lies inside the bounds");
  if (inside > std::numeric_limits<std::uint32_t>::max())
    throw IoError("point cloud: " + std::to_string(inside) + " points is more than this build handles (2^32 - 1)");
  if (o.bounds) lo_x = o.bounds->x0, hi_x = o.bounds->x1, lo_y = o.bounds->y0, hi_y = o.bounds->y1;

  // the grid: multiples of res, snapped outwards; checked in double before any int conversion
  const double cols_d = std::ceil(hi_x / res) - std::floor(lo_x / res) + 2.0;
  const double rows_d = std::ceil(hi_y / res) - std::floor(lo_y / res) + 2.0;
  const double max_cells = std::min(o.max_cells, kMaxPointCloudCells);
  if (!(cols_d * rows_d <= max_cells) || cols_d > std::numeric_limits<int>::max() / 2 ||
      rows_d > std::numeric_limits<int>::max() / 2)
    throw IoError("point cloud: the map would be " + fmt_count(cols_d - 2.0) + " x " + fmt_count(rows_d - 2.0) +
                  " cells (" + fmt_num(hi_x - lo_x) + " x " + fmt_num(hi_y - lo_y) + " m at " + fmt_num(res) +
                  " m), more than the limit of " + fmt_num(max_cells) +
                  " cells; use a coarser resolution or bounds");
  // points that repeat count once: a small binary_compressed PCD of 4e6 points on two corners
  // (546 KB) passed as 4e6 points and made 2.6e8 cells (2.2 GB), and one point repeated 64 times
  // per 8 x 8-cell block passed a per-block count. The distinct cells are counted exactly: the
  // points' cell indices sorted (8 bytes per point, beside the points already in memory)
  double distinct = static_cast<double>(inside);
  const bool per_point_rule = !o.bounds && o.max_cells_per_point > 0.0 && cols_d * rows_d > 1e7;
  if (per_point_rule && cols_d * rows_d <= o.max_cells_per_point * distinct) {
    const double gx = std::floor(lo_x / res), gy = std::floor(lo_y / res);
    std::vector<std::uint64_t> cell;
    cell.reserve(inside);
    for (std::size_t i = 0; i < n; ++i) {
      double x, y, z;
      get(i, x, y, z);
      if (!(std::isfinite(x) && std::isfinite(y) && fits_float(z))) continue;
      const auto cx = static_cast<std::uint64_t>(std::max(0.0, std::floor(x / res) - gx));
      const auto cy = static_cast<std::uint64_t>(std::max(0.0, std::floor(y / res) - gy));
      cell.push_back(cy * static_cast<std::uint64_t>(cols_d) + cx);
    }
    std::sort(cell.begin(), cell.end());
    distinct = static_cast<double>(std::unique(cell.begin(), cell.end()) - cell.begin());
  }
  if (per_point_rule && cols_d * rows_d > o.max_cells_per_point * distinct)
    throw IoError("point cloud: " + fmt_count(static_cast<double>(inside)) + " points" +
                  (distinct < static_cast<double>(inside) ? " (on " + fmt_count(distinct) + " distinct cells)" : std::string()) +
                  " span " + fmt_num(hi_x - lo_x) + " x " +
                  fmt_num(hi_y - lo_y) + " m, a map of " + fmt_count(cols_d - 2.0) + " x " + fmt_count(rows_d - 2.0) +
                  " cells at " + fmt_num(res) + " m (" + fmt_num(cols_d * rows_d / distinct) +
                  " cells per point, more than max_cells_per_point = " + fmt_num(o.max_cells_per_point) +
                  "): stray points far from the rest? crop the cloud, give bounds or use a coarser resolution");
  // the same floor formulas as ElevationMap::cell_of, so every point in the extent lands on the grid
  double x_min = std::floor(lo_x / res) * res;
  if (std::floor((lo_x - x_min) / res) < 0.0) x_min -= res;
  double y_max = std::ceil(hi_y / res) * res;
  if (std::floor((y_max - hi_y) / res) < 0.0) y_max += res;
  int cols = std::max(1, static_cast<int>(std::ceil((hi_x - x_min) / res)));
  int rows = std::max(1, static_cast<int>(std::ceil((y_max - lo_y) / res)));
  if (!o.bounds) {
    // points on the upper x or lower y grid line belong to one more column or row
    cols = std::max(cols, static_cast<int>(std::floor((hi_x - x_min) / res)) + 1);
    rows = std::max(rows, static_cast<int>(std::floor((y_max - lo_y) / res)) + 1);
  }
  const std::size_t cells = static_cast<std::size_t>(rows) * cols;

  try {
    ElevationMap map(rows, cols, res, x_min, y_max);
    // the cell of point i, or cells when it is skipped
    const auto cell_index = [&](std::size_t i, double& z) {
      double x, y;
      get(i, x, y, z);
      if (!(std::isfinite(x) && std::isfinite(y) && fits_float(z))) return cells;
      if (o.bounds && !o.bounds->contains({x, y})) return cells;
      const Cell c = map.cell_of({x, y});
      if (!map.contains(c)) return cells;
      return static_cast<std::size_t>(c.row) * cols + c.col;
    };

    // pass 2 and 3: counting sort of the z values by cell. start[c] counts, then (prefix sums)
    // ends, then (placing each z at --start[c]) begins of the cells; start[cells] = total.
    std::vector<std::uint32_t> start(cells + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      double z;
      const std::size_t c = cell_index(i, z);
      if (c < cells) ++start[c];
    }
    for (std::size_t c = 1; c <= cells; ++c) start[c] += start[c - 1];
    std::vector<float> zs(start[cells]);
    for (std::size_t i = 0; i < n; ++i) {
      double z;
      const std::size_t c = cell_index(i, z);
      if (c < cells) zs[--start[c]] = static_cast<float>(z);
    }

    // the density: points per occupied cell (a histogram up to 255, larger counts kept exactly)
    std::vector<std::size_t> hist(257, 0);
    std::vector<std::uint32_t> big;
    std::size_t occupied = 0, most = 0;
    for (std::size_t c = 0; c < cells; ++c) {
      const std::size_t count = start[c + 1] - start[c];
      if (count == 0) continue;
      ++occupied;
      most = std::max(most, count);
      if (count + 1 < hist.size()) {
        ++hist[count];
      } else {
        ++hist.back();
        big.push_back(static_cast<std::uint32_t>(count));
      }
    }
    const double median =
        occupied == 0 ? 0.0 : 0.5 * (count_of_rank(hist, big, (occupied - 1) / 2) + count_of_rank(hist, big, occupied / 2));
    const int min_points = o.min_points > 0 ? o.min_points : min_points_for_density(median);

    // per cell the points below the ceiling are ground (all of them for Quantile); they are moved
    // to the front of the cell's range
    const bool morph = o.ground_method == GroundMethod::Morphological;
    std::vector<float> ceiling;
    if (morph) {
      std::vector<float> lowest(cells, std::numeric_limits<float>::quiet_NaN());
      for (std::size_t c = 0; c < cells; ++c)
        if (start[c + 1] > start[c]) lowest[c] = *std::min_element(zs.data() + start[c], zs.data() + start[c + 1]);
      ceiling = ground_ceiling(lowest, rows, cols, res, o.morphological);
    }

    // per cell: the ground_quantile quantile of the ground points (linear interpolation between
    // order statistics)
    std::vector<float>& h = map.heights();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::size_t ground = 0, most_ground = 0;
    for (std::size_t c = 0; c < cells; ++c) {
      float* b = zs.data() + start[c];
      std::size_t count = start[c + 1] - start[c];
      if (morph && count > 0) {
        const float top = ceiling[c];
        count = static_cast<std::size_t>(std::partition(b, b + count, [top](float z) { return z < top; }) - b);
      }
      ground += count;
      most_ground = std::max(most_ground, count);
      h[c] = count < static_cast<std::size_t>(min_points) ? nan : quantile_in_place(b, count, o.ground_quantile);
    }
    if (is_ground) {  // the same test per point, in the points' order
      is_ground->assign(n, 0);
      for (std::size_t i = 0; i < n; ++i) {
        double z;
        const std::size_t c = cell_index(i, z);
        if (c < cells) (*is_ground)[i] = !morph || static_cast<float>(z) < ceiling[c];
      }
    }
    if (o.fill_holes > 0) fill_small_holes(map, o.fill_holes);
    const std::size_t known = map.known_count();
    if (info) {
      info->points = start[cells];
      info->occupied_cells = occupied;
      info->median_points_per_cell = median;
      info->max_points_per_cell = most;
      info->min_points = min_points;
      info->ground_points = ground;
      info->known_cells = known;
      info->ground_method = o.ground_method;
    }
    if (known == 0 && o.require_known_cell) {
      std::string msg = "point cloud: no cell has " + std::to_string(min_points) + " or more " +
                        (morph ? "ground points" : "points") + " (" + std::to_string(start[cells]) + " points in " +
                        std::to_string(occupied) + " cells: " + fmt_num(median) + " in the median cell, at most " +
                        std::to_string(most) + " in one";
      if (morph)
        msg += "; the morphological filter kept " + std::to_string(ground) + " as ground, at most " +
               std::to_string(most_ground) + " in a cell";
      msg += "): ";
      if (most_ground == 0)
        throw PointCloudOptionError("ground_method", msg + "the filter took no point for ground; raise "
                                                           "morphological.initial_distance or use ground_method Quantile");
      const std::size_t works = std::min<std::size_t>(most_ground, min_points_for_density(median));
      msg += "set min_points to " + std::to_string(works) +
             (o.min_points > 0 ? " (or 0 to follow the cloud's density)" : "") + ", or use a coarser resolution";
      throw PointCloudOptionError("min_points", msg);
    }
    return map;
  } catch (const std::bad_alloc&) {
    throw IoError("point cloud: not enough memory for a map of " + std::to_string(cols) + " x " +
                  std::to_string(rows) + " cells from " + std::to_string(inside) + " points");
  }
}

}  // namespace

const char* to_string(GroundMethod m) {
  switch (m) {
    case GroundMethod::Quantile: return "Quantile";
    case GroundMethod::Morphological: return "Morphological";
  }
  return "unknown";
}

void check_point_cloud_options(const PointCloudOptions& options) { validate(options); }

GroundMethod parse_ground_method(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "morphological") return GroundMethod::Morphological;
  if (n == "quantile") return GroundMethod::Quantile;
  throw PointCloudOptionError("ground_method", "point cloud: the ground method must be morphological or quantile (got '" + name + "')");
}

int min_points_for_density(double median_points_per_cell) {
  if (!(median_points_per_cell >= 4.0)) return 1;
  return static_cast<int>(std::min(3.0, std::floor(median_points_per_cell / 4.0)));
}

ElevationMap elevation_from_points(const double* xyz, std::size_t n, const PointCloudOptions& options, PointCloudInfo* info,
                                   std::vector<std::uint8_t>* is_ground) {
  if (n > 0 && xyz == nullptr) throw IoError("point cloud: null point array");
  return from_points(n, options, info, is_ground, [xyz](std::size_t i, double& x, double& y, double& z) {
    x = xyz[3 * i];
    y = xyz[3 * i + 1];
    z = xyz[3 * i + 2];
  });
}

ElevationMap elevation_from_points(const std::vector<Point3>& points, const PointCloudOptions& options,
                                   PointCloudInfo* info) {
  return from_points(points.size(), options, info, nullptr, [&points](std::size_t i, double& x, double& y, double& z) {
    x = points[i].x;
    y = points[i].y;
    z = points[i].z;
  });
}

}  // namespace trg::io
