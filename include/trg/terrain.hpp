// trg: 2.5D elevation map (the terrain every other part reads).
//
// Conventions (drawn in docs/conventions.md):
//   x east, y north, z up, all in metres, in the map's own frame.
//   Row 0 is the northern-most row (as in a north-up GeoTIFF), column 0 the western-most.
//   Cell (row, col) covers x in [x_min + col*res, x_min + (col+1)*res) and
//   y in (y_max - (row+1)*res, y_max - row*res]; its height sits at the cell centre.
//   NaN = unknown.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace trg {

/// Integer cell index.
struct Cell {
  int row = 0;
  int col = 0;
};

/// A 2D point in the map frame [m].
struct Point2 {
  double x = 0.0;
  double y = 0.0;
};

/// A 3D point in the map frame [m].
struct Point3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

/// An axis-aligned box [x0, x1] x [y0, y1] in the map frame [m].
struct Box {
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;
  bool contains(Point2 p) const { return p.x >= x0 && p.x <= x1 && p.y >= y0 && p.y <= y1; }
  /// The box of half-width r around c.
  static Box around(Point2 c, double r) { return {c.x - r, c.y - r, c.x + r, c.y + r}; }
};

/// Regular grid of heights [m], row-major, NaN = unknown.
class ElevationMap {
 public:
  ElevationMap() = default;

  /// A rows x cols map of unknown heights with cell size `resolution` [m] whose north-west
  /// corner is at (x_min, y_max). Throws std::invalid_argument on a non-positive size or
  /// resolution.
  ElevationMap(int rows, int cols, double resolution, double x_min = 0.0, double y_max = 0.0);

  /// A map from given heights (row-major, rows*cols values). ±inf values become unknown.
  ElevationMap(int rows, int cols, double resolution, double x_min, double y_max,
               std::vector<float> heights);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  double resolution() const { return resolution_; }
  double x_min() const { return x_min_; }
  double y_max() const { return y_max_; }
  double x_max() const { return x_min_ + cols_ * resolution_; }
  double y_min() const { return y_max_ - rows_ * resolution_; }
  bool empty() const { return rows_ == 0 || cols_ == 0; }

  /// True when the cell index lies on the grid.
  bool contains(Cell c) const { return c.row >= 0 && c.col >= 0 && c.row < rows_ && c.col < cols_; }
  /// True when the world point (x, y) [m] lies on the grid.
  bool contains(Point2 p) const { return contains(cell_of(p)); }

  /// Cell holding the world point (x, y) [m] (may be off the grid: check with contains()).
  Cell cell_of(Point2 p) const;
  /// World position [m] of the centre of a cell.
  Point2 center_of(Cell c) const;

  /// Height of a cell [m]; NaN when unknown. The cell must be on the grid.
  float at(int row, int col) const { return heights_[static_cast<std::size_t>(row) * cols_ + col]; }
  float& at(int row, int col) { return heights_[static_cast<std::size_t>(row) * cols_ + col]; }
  /// Pointer to the first height of a row (the row must be on the grid).
  const float* row_data(int row) const { return heights_.data() + static_cast<std::size_t>(row) * cols_; }
  /// Height [m] of the cell holding (x, y); NaN when unknown or off the map.
  float height_at(Point2 p) const;
  /// True when the cell holding (x, y) is on the map and its height is known.
  bool known(Point2 p) const;

  /// The cells whose centres lie in `box` [m], as a map aligned to this one's grid (same
  /// resolution, origin on a cell corner); clipped to the map. Throws std::invalid_argument
  /// when the box misses the map.
  ElevationMap crop(const Box& box) const;

  /// Number of cells with a known height.
  std::size_t known_count() const;
  /// Lowest and highest known height [m] (NaN, NaN when nothing is known).
  std::pair<float, float> height_range() const;

  const std::vector<float>& heights() const { return heights_; }
  std::vector<float>& heights() { return heights_; }

 private:
  int rows_ = 0;
  int cols_ = 0;
  double resolution_ = 0.0;
  double x_min_ = 0.0;
  double y_max_ = 0.0;
  std::vector<float> heights_;
};

}  // namespace trg
