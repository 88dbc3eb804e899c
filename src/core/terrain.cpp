#include "trg/terrain.hpp"

#include "huge_pages.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace trg {

namespace {
void check_geometry(int rows, int cols, double resolution, double x_min, double y_max) {
  if (rows <= 0 || cols <= 0)
    throw std::invalid_argument("ElevationMap: size must be positive, got " +
                                std::to_string(rows) + " x " + std::to_string(cols) + " cells");
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    throw std::invalid_argument("ElevationMap: resolution must be a positive number of metres, got " +
                                std::to_string(resolution));
  if (!std::isfinite(x_min) || !std::isfinite(y_max))
    throw std::invalid_argument("ElevationMap: origin must be finite");
  if (static_cast<double>(rows) * cols > 2.0e9)
    throw std::invalid_argument("ElevationMap: " + std::to_string(rows) + " x " +
                                std::to_string(cols) + " cells is more than 2e9 cells");
}
}  // namespace

ElevationMap::ElevationMap(int rows, int cols, double resolution, double x_min, double y_max)
    : rows_(rows), cols_(cols), resolution_(resolution), x_min_(x_min), y_max_(y_max) {
  check_geometry(rows, cols, resolution, x_min, y_max);
  detail::assign_huge(heights_, static_cast<std::size_t>(rows) * cols, std::numeric_limits<float>::quiet_NaN());
}

ElevationMap::ElevationMap(int rows, int cols, double resolution, double x_min, double y_max,
                           std::vector<float> heights)
    : rows_(rows), cols_(cols), resolution_(resolution), x_min_(x_min), y_max_(y_max),
      heights_(std::move(heights)) {
  check_geometry(rows, cols, resolution, x_min, y_max);
  if (heights_.size() != static_cast<std::size_t>(rows) * cols)
    throw std::invalid_argument("ElevationMap: " + std::to_string(heights_.size()) +
                                " heights given for " + std::to_string(rows) + " x " +
                                std::to_string(cols) + " cells");
  for (float& h : heights_)
    if (std::isinf(h)) h = std::numeric_limits<float>::quiet_NaN();
}

Cell ElevationMap::cell_of(Point2 p) const {
  const double c = std::floor((p.x - x_min_) / resolution_);
  const double r = std::floor((y_max_ - p.y) / resolution_);
  // clamp far-away points so that the conversion to int is defined; they stay off the grid
  const auto clamp = [](double v) { return static_cast<int>(std::clamp(v, -1.0e9, 1.0e9)); };
  if (!std::isfinite(c) || !std::isfinite(r)) return {-1, -1};
  return {clamp(r), clamp(c)};
}

Point2 ElevationMap::center_of(Cell c) const {
  return {x_min_ + (c.col + 0.5) * resolution_, y_max_ - (c.row + 0.5) * resolution_};
}

float ElevationMap::height_at(Point2 p) const {
  const Cell c = cell_of(p);
  if (!contains(c)) return std::numeric_limits<float>::quiet_NaN();
  return at(c.row, c.col);
}

bool ElevationMap::known(Point2 p) const { return !std::isnan(height_at(p)); }

ElevationMap ElevationMap::crop(const Box& box) const {
  // columns whose centre x lies in [x0, x1], rows whose centre y lies in [y0, y1]
  const int c0 = std::max(0, static_cast<int>(std::ceil((box.x0 - x_min_) / resolution_ - 0.5)));
  const int c1 = std::min(cols_ - 1, static_cast<int>(std::floor((box.x1 - x_min_) / resolution_ - 0.5)));
  const int r0 = std::max(0, static_cast<int>(std::ceil((y_max_ - box.y1) / resolution_ - 0.5)));
  const int r1 = std::min(rows_ - 1, static_cast<int>(std::floor((y_max_ - box.y0) / resolution_ - 0.5)));
  if (c1 < c0 || r1 < r0) throw std::invalid_argument("ElevationMap::crop: the box misses the map");
  ElevationMap out(r1 - r0 + 1, c1 - c0 + 1, resolution_, x_min_ + c0 * resolution_, y_max_ - r0 * resolution_);
  for (int r = r0; r <= r1; ++r)
    std::copy(row_data(r) + c0, row_data(r) + c1 + 1, out.heights_.begin() + static_cast<std::size_t>(r - r0) * out.cols_);
  return out;
}

std::size_t ElevationMap::known_count() const {
  return static_cast<std::size_t>(
      std::count_if(heights_.begin(), heights_.end(), [](float h) { return !std::isnan(h); }));
}

std::pair<float, float> ElevationMap::height_range() const {
  float lo = std::numeric_limits<float>::infinity(), hi = -lo;
  for (float h : heights_)
    if (!std::isnan(h)) {
      lo = std::min(lo, h);
      hi = std::max(hi, h);
    }
  if (lo > hi) return {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::quiet_NaN()};
  return {lo, hi};
}

}  // namespace trg
