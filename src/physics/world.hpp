// trg physics: the terrain as a MuJoCo height field, and the world (terrain + one robot) as a
// compiled MuJoCo model.
//
// Height field layout. MuJoCo samples a height field at grid vertices: vertex (r, c) of an
// nrow x ncol field of size (sx, sy, sz, base) sits at x = -sx + 2 sx c / (ncol - 1),
// y = -sy + 2 sy r / (nrow - 1) in the geom's frame, at height data[r ncol + c] * sz (data in
// [0, 1]), and row 0 is at -y (south). An ElevationMap holds heights at cell centres with row 0
// in the north. So each map cell becomes one vertex (the vertex spacing is the map's
// resolution), the rows are flipped, sx = (ncol - 1) res / 2 and the geom sits at the centre of
// the cell centres, at the lowest height, with sz the height span. The surface between vertices
// is MuJoCo's triangulation (two triangles per square): a one-cell step of height h becomes a
// ramp h high and one cell wide, so step tests need a fine grid.
//
// Unknown cells (NaN) get the height of the nearest known cell (breadth-first from the known
// cells, 8-connected; ties go to the first neighbour in a fixed order), so the physics sees
// ground where the map has none; they are counted and marked, and the evaluator reports the
// time the robot's feet spend on them. A border of `border` metres around the map repeats the
// edge cells, so that a foot just past the edge does not drop off the world; leaving the map is
// judged on the trunk (an outcome of its own).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "physics/robot.hpp"
#include "trg/terrain.hpp"

namespace trg::physics {

struct TerrainOptions {
  double border = 1.0;         ///< edge cells repeated this far outside the map [m]
  double base = 0.5;           ///< thickness of the height field below its lowest point [m]
  double min_span = 0.01;      ///< smallest elevation range sz [m] (a flat map still needs sz > 0)
  std::int64_t max_cells = 25'000'000;  ///< refuse larger height fields (100 MB of floats)
};

/// The map as MuJoCo height-field data (with the border).
struct HeightField {
  int nrow = 0, ncol = 0;  ///< vertices; row 0 south
  double resolution = 0;   ///< vertex spacing [m]
  double cx = 0, cy = 0;   ///< world position of the field's centre [m]
  double sx = 0, sy = 0;   ///< half extents: size[0], size[1] [m]
  double z0 = 0;           ///< world height of data 0 (the geom's z) [m]
  double sz = 0;           ///< elevation range: size[2] [m]
  double base = 0;         ///< size[3] [m]
  std::vector<float> data;  ///< nrow * ncol values in [0, 1]
  int border = 0;           ///< border width in cells
  std::int64_t unknown_cells = 0;  ///< map cells that were NaN and were filled
  Box map_box;              ///< the map's own extent (cell corners) [m]
  /// Map-sized mask (map rows, north first) of the filled cells; empty when none was unknown.
  std::vector<std::uint8_t> filled;
  int map_rows = 0, map_cols = 0;
  double map_x_min = 0, map_y_max = 0;

  /// Height of the vertex nearest (x, y) [m] (clamped to the field).
  double vertex_height(double x, double y) const;
  /// True when (x, y) lies on a map cell that was unknown (filled for physics).
  bool on_filled_cell(double x, double y) const;
};

/// Converts a map. Throws std::invalid_argument for an empty map, one with no known cell, or a
/// field over options.max_cells.
HeightField make_height_field(const ElevationMap& map, const TerrainOptions& options = {});

/// The compiled world: the height field, one robot, lights; built once per map and robot,
/// copied for each run (make_run_model) so that runs can go in parallel.
class World {
 public:
  /// Composes the MJCF (the robot file is <include>d; the world file lives in a MuJoCo virtual
  /// file system, so nothing is written to disk), compiles it and fills the height field.
  /// Throws PhysicsError (MJCF errors name the robot file) or std::invalid_argument (map).
  World(const ElevationMap& map, const RobotSpec& robot, const TerrainOptions& options = {});
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const mjModel* model() const { return model_.get(); }
  const HeightField& terrain() const { return terrain_; }
  const RobotSpec& robot() const { return robot_; }
  int terrain_geom() const { return terrain_geom_; }
  int trunk_body() const { return trunk_body_; }
  const std::vector<int>& feet_geoms() const { return feet_geoms_; }
  /// Per geom: 1 when it belongs to a trg_fall body.
  const std::vector<std::uint8_t>& fall_geom() const { return fall_geom_; }
  /// Per geom: index in feet_geoms() or -1.
  const std::vector<int>& foot_index() const { return foot_index_; }

  /// A copy of the model whose geoms all have sliding friction `friction` (MuJoCo combines two
  /// geoms' friction with max(), so every contact with the ground slides at `friction`;
  /// torsional and rolling friction stay the robot file's).
  ModelPtr make_run_model(double friction) const;

  /// The MJCF text this world was compiled from (for the record).
  const std::string& xml() const { return xml_; }

 private:
  RobotSpec robot_;
  HeightField terrain_;
  std::string xml_;
  ModelPtr model_;
  int terrain_geom_ = -1, trunk_body_ = -1;
  std::vector<int> feet_geoms_, foot_index_;
  std::vector<std::uint8_t> fall_geom_;
};

}  // namespace trg::physics
