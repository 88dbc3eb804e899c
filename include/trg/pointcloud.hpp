// trg: elevation maps from point clouds (SLAM maps, lidar scans, photogrammetry).
//
// Two ways in:
//   - elevation_from_points(): an in-memory N x 3 array of x, y, z [m] (for bindings and ROS
//     nodes); needs nothing but the core, no PCL.
//   - load_point_cloud(): a .pcd or .ply file read with PCL's io, then the same as above.
//
// How heights are made (see docs/pointclouds.md):
//   1. The map covers the xy bounding box of the finite points (or `bounds` when given),
//      snapped outwards to the grid of multiples of `resolution`: x_min = floor(x_lo / res) res,
//      y_max = ceil(y_hi / res) res. Cells follow ElevationMap's conventions (row 0 north).
//   2. Each point goes to the cell that holds its (x, y) (ElevationMap::cell_of).
//   3. Ground points (`ground_method`):
//      - Morphological (default): a progressive morphological filter (Zhang et al. 2003, the
//        grid form of PCL's ApproximateProgressiveMorphologicalFilter) on the grid of per-cell
//        minima: the grid is opened (erosion then dilation, square windows of 3, 5, 9, 17, ...
//        cells up to `morphological.max_window` metres), and a point more than a threshold above
//        the opened surface of its cell is not ground. The threshold starts at
//        `initial_distance` and grows with the window by `slope` x the window's growth, up to
//        `max_distance`. A cell whose points all lie above the ground of its neighbourhood
//        (only canopy or overhang returns) thus loses them, where a per-cell statistic could
//        not tell them from ground.
//      - Quantile: every point of a cell is a candidate (no filter), as before.
//   4. Per cell with at least `min_points` ground points, the height is the `ground_quantile`
//      quantile of their z, by linear interpolation between order statistics (numpy's default
//      "linear" method): with the n values sorted, z_(0) <= ... <= z_(n-1),
//      h = z_(k) + f (z_(k+1) - z_(k)) where q (n-1) = k + f. Cells with fewer are unknown (NaN).
//      `min_points` = 0 (the default) follows the cloud's density: floor(m / 4) clamped to
//      [1, 3], m the median number of points in the cells that have any.
//   5. Optionally, small holes are filled (see `fill_holes`).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "trg/io.hpp"
#include "trg/terrain.hpp"

namespace trg::io {

/// A PointCloudOptions value that is out of range, or that does not fit the cloud (no cell
/// reaches min_points): an IoError that also names the field to change ("min_points",
/// "morphological.max_window", ...), so that a command line can name its own option for it.
class PointCloudOptionError : public IoError {
 public:
  PointCloudOptionError(std::string field, const std::string& message) : IoError(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// How a cell's ground points are chosen (see the top of this file and docs/pointclouds.md).
enum class GroundMethod {
  /// Every point of the cell; its height is their `ground_quantile` quantile (trg before the
  /// filter; right for clouds of many points per cell with little above the ground).
  Quantile,
  /// A progressive morphological filter removes the points above the ground of their
  /// neighbourhood first (canopy, overhangs, people), also in cells that have no ground return.
  Morphological,
};

/// "Quantile" or "Morphological".
const char* to_string(GroundMethod m);
/// "morphological" or "quantile" (any case) -> the method; anything else throws
/// PointCloudOptionError("ground_method") listing the two. For command lines, bindings and ROS
/// parameters.
GroundMethod parse_ground_method(const std::string& name);

/// The progressive morphological filter (Zhang et al. 2003; PCL's
/// ApproximateProgressiveMorphologicalFilter is the same filter on its own grid). Windows are
/// squares of w_k = 2 * 2^k + 1 cells (3, 5, 9, 17, ...) while w_k <= max(3, max_window /
/// resolution); a point is not ground when it lies `dh_k` or more above the opened surface at
/// its cell in any round k: dh_0 = initial_distance, dh_k = min(max_distance, slope * (w_k -
/// w_{k-1}) * resolution + initial_distance). Unlike PCL's grid, beyond the map's border is
/// treated as cells without points (as a hole inside the map is), so that a slope rising
/// towards the border keeps its ground there.
struct MorphologicalFilterOptions {
  /// Largest window [m]: objects narrower than this with no ground return under them are
  /// removed; ground features narrower than this that rise more than the threshold are lost
  /// too (cells unknown). Positive and finite.
  double max_window = 2.0;
  /// Slope (rise over run, tan of the angle) the ground may have and still be kept by the
  /// growing windows; 1 = 45 deg, steeper than any robot climbs. Finite, >= 0.
  double slope = 1.0;
  /// Height above the opened surface [m] within which a point is ground in the first round
  /// (3 x 3 cells): more than the noise and the relief inside a cell, less than the lowest
  /// object to remove. Positive and finite.
  double initial_distance = 0.15;
  /// Cap of the threshold [m]: a point this far above the opened surface is never ground.
  /// Finite, >= initial_distance.
  double max_distance = 0.5;
};

/// How to turn a point cloud into an ElevationMap.
struct PointCloudOptions {
  /// Cell size [m]. Must be positive and finite (there is no sensible default: it is the
  /// map's resolution, choose it from the cloud's density and the robot's size).
  double resolution = 0.0;
  /// How a cell's ground points are chosen. Morphological (default) keeps canopy and overhangs
  /// out of the ground at any density; Quantile gives trg's earlier maps.
  GroundMethod ground_method = GroundMethod::Morphological;
  /// The filter's parameters (ground_method = Morphological).
  MorphologicalFilterOptions morphological;
  /// A cell needs at least this many ground points to get a height; cells with fewer are
  /// unknown. 0 (default) follows the cloud's density: floor(m / 4) clamped to [1, 3], m the
  /// median number of points in the cells that have any (1 for voxel-filtered maps of one or two
  /// points per cell, 3 from 12 points per cell on). Must be >= 0.
  int min_points = 0;
  /// Quantile of the z values of a cell's ground points taken as its height, in [0, 1]: 0 =
  /// lowest, 0.5 = median. The default 0.1 discards a low outlier in cells of 10+ points. It is
  /// no defence against points above the ground by itself (the interpolation mixes the next
  /// order statistic in, and a cell of one or two points has no low quantile to speak of): the
  /// morphological filter removes those first.
  double ground_quantile = 0.1;
  /// Fill unknown regions (8-connected groups of unknown cells) whose bounding box is at most
  /// `fill_holes` cells wide and high and that do not touch the map's edge, from their known
  /// neighbours (onion peeling: each pass gives the unknown cells next to known ones the mean
  /// of their known 8-neighbours). 0 = off. Larger unknown areas and the unknown region along
  /// the map's border are never filled: nothing was measured there.
  int fill_holes = 0;
  /// Map extent [m] in the map frame; points outside are ignored. Default: the bounding box of
  /// the points. Either way the extent is snapped outwards to the resolution grid.
  std::optional<Box> bounds;
  /// Refuse (IoError naming the size) maps of more cells than this, at most kMaxPointCloudCells:
  /// one stray point far away would otherwise make a huge, nearly empty map. A robot-side
  /// caller sets its memory budget here (each cell costs about 8 bytes while binning, 28 with
  /// the morphological filter, whose grid is padded by its largest half-window).
  double max_cells = 2.0e9;
  /// Without bounds, the map's extent is the points' own: refuse (IoError naming the size and
  /// the points) a map of more than 1e7 cells with more than this many cells per point, which a
  /// handful of stray points far apart ask for (two points 2 km apart at 0.1 m: 4e8 cells, 3 GB
  /// while binning). 0 = no such check. A real cloud has a few cells per point at most.
  double max_cells_per_point = 64.0;
  /// Throw an IoError when no cell gets a height, saying which option to change and to what
  /// (a map loader sets this; a robot integrating partial scans may not want it).
  bool require_known_cell = false;
};

/// What elevation_from_points() found (optional output).
struct PointCloudInfo {
  std::size_t points = 0;            ///< finite points on the map (inside the bounds)
  std::size_t occupied_cells = 0;    ///< cells with at least one point
  double median_points_per_cell = 0; ///< over the occupied cells
  std::size_t max_points_per_cell = 0;
  int min_points = 0;                ///< the min_points used (the density's when options gave 0)
  std::size_t ground_points = 0;     ///< points taken as ground (all of them for Quantile)
  std::size_t known_cells = 0;       ///< cells with a height (after hole filling)
  GroundMethod ground_method = GroundMethod::Morphological;
};

/// Throws PointCloudOptionError (naming the field) when an option is out of range, as
/// elevation_from_points() does before it reads a point: a caller can check options before it
/// reads a file. The filter's fields are checked whatever the ground method.
void check_point_cloud_options(const PointCloudOptions& options);

/// The min_points that min_points = 0 stands for, from the median number of points in the
/// occupied cells: floor(median / 4) clamped to [1, 3].
int min_points_for_density(double median_points_per_cell);

/// Largest map elevation_from_points() makes (rows x cols); bigger requests throw IoError.
inline constexpr double kMaxPointCloudCells = 2.0e9;

/// An elevation map from `n` points stored row-major as x0 y0 z0 x1 y1 z1 ... [m]. Points with a
/// non-finite coordinate, or a z beyond float's range (heights are floats), are skipped. Throws IoError for: no points, no finite point, a
/// resolution that is not a positive number, min_points < 0, a quantile outside [0, 1],
/// negative fill_holes, invalid bounds, bounds containing no point, or a map of more than
/// kMaxPointCloudCells cells (the message names the size), a filter parameter out of range
/// (the message names the field), and, with require_known_cell, a map without a known cell.
/// Fills `info` when given, and `is_ground` (n flags in the points' order: 1 = taken as ground,
/// 0 = above the ground, skipped or off the map) when given. Does not need PCL.
ElevationMap elevation_from_points(const double* xyz, std::size_t n, const PointCloudOptions& options,
                                   PointCloudInfo* info = nullptr, std::vector<std::uint8_t>* is_ground = nullptr);
/// The same from a vector of points (Point3 is three doubles, so this is the array overload;
/// an std::vector<Eigen::Vector3d> can be passed as `reinterpret_cast<const double*>(v.data())`
/// with n = v.size(), since Eigen::Vector3d is three packed doubles). The public API does
/// not depend on Eigen.
ElevationMap elevation_from_points(const std::vector<Point3>& points, const PointCloudOptions& options,
                                   PointCloudInfo* info = nullptr);

/// Reads a point cloud file with PCL, chosen by its extension: .pcd (ascii, binary or
/// binary_compressed) or .ply (ascii or binary), and makes an elevation map of it as
/// elevation_from_points() does. The x, y and z fields may be float or double (any other
/// fields are ignored). Throws IoError, naming the file, for: no such file, a directory, an
/// unknown extension, a file PCL cannot parse (malformed, truncated), a cloud without x, y or
/// z, and every error of elevation_from_points(). Throws IoError "built without PCL" when the
/// library was built without it. PCL's console output is silenced while the file is read (PCL's
/// verbosity is process-wide; it is restored afterwards).
ElevationMap load_point_cloud(const std::string& path, const PointCloudOptions& options, PointCloudInfo* info = nullptr);

}  // namespace trg::io
