// The elevation map as a MuJoCo height field, and the composed world model.
#include "physics/world.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <stdexcept>

namespace trg::physics {

namespace {
std::string fmt_num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
}  // namespace

double HeightField::vertex_height(double x, double y) const {
  const int c = std::clamp(static_cast<int>(std::lround((x - (cx - sx)) / resolution)), 0, ncol - 1);
  const int r = std::clamp(static_cast<int>(std::lround((y - (cy - sy)) / resolution)), 0, nrow - 1);
  return z0 + data[static_cast<std::size_t>(r) * ncol + c] * sz;
}

bool HeightField::on_filled_cell(double x, double y) const {
  if (filled.empty()) return false;
  const double fc = std::floor((x - map_x_min) / resolution), fr = std::floor((map_y_max - y) / resolution);
  if (fc < 0 || fr < 0 || fc >= map_cols || fr >= map_rows) return false;
  return filled[static_cast<std::size_t>(fr) * map_cols + static_cast<std::size_t>(fc)] != 0;
}

HeightField make_height_field(const ElevationMap& map, const TerrainOptions& o) {
  if (map.empty()) throw std::invalid_argument("physics terrain: the map is empty");
  if (!(o.border >= 0) || !(o.base > 0) || !(o.min_span > 0))
    throw std::invalid_argument("physics terrain: border must be >= 0, base and min_span > 0");
  const int R = map.rows(), C = map.cols();
  const double res = map.resolution();
  const int b = static_cast<int>(std::min<double>(std::ceil(o.border / res - 1e-9), 100000.0));
  const std::int64_t nrow = static_cast<std::int64_t>(R) + 2 * b, ncol = static_cast<std::int64_t>(C) + 2 * b;
  if (nrow * ncol > o.max_cells)
    throw std::invalid_argument("physics terrain: a " + std::to_string(ncol) + " x " + std::to_string(nrow) +
                                " height field exceeds the limit of " + std::to_string(o.max_cells) + " cells");
  if (nrow < 2 || ncol < 2) throw std::invalid_argument("physics terrain: the height field needs at least 2 x 2 cells");

  // fill unknown cells from the nearest known one (multi-source breadth-first search)
  std::vector<float> h = map.heights();
  std::vector<std::uint8_t> filled(h.size(), 0);
  std::deque<int> queue;
  std::int64_t unknown = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (std::isnan(h[i])) {
      filled[i] = 1;
      ++unknown;
    } else {
      queue.push_back(static_cast<int>(i));
    }
  }
  if (queue.empty()) throw std::invalid_argument("physics terrain: no cell of the map has a known height");
  std::vector<std::uint8_t> done(h.size(), 0);
  for (int i : queue) done[i] = 1;
  static const int dr[8] = {-1, 1, 0, 0, -1, -1, 1, 1}, dc[8] = {0, 0, -1, 1, -1, 1, -1, 1};
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    const int r = i / C, c = i % C;
    for (int k = 0; k < 8; ++k) {
      const int rr = r + dr[k], cc = c + dc[k];
      if (rr < 0 || cc < 0 || rr >= R || cc >= C) continue;
      const int j = rr * C + cc;
      if (done[j]) continue;
      done[j] = 1;
      h[j] = h[i];
      queue.push_back(j);
    }
  }

  HeightField f;
  f.nrow = static_cast<int>(nrow);
  f.ncol = static_cast<int>(ncol);
  f.resolution = res;
  f.border = b;
  f.unknown_cells = unknown;
  f.map_box = {map.x_min(), map.y_min(), map.x_max(), map.y_max()};
  f.map_rows = R;
  f.map_cols = C;
  f.map_x_min = map.x_min();
  f.map_y_max = map.y_max();
  if (unknown > 0) f.filled = std::move(filled);
  f.cx = map.x_min() + 0.5 * C * res;
  f.cy = map.y_max() - 0.5 * R * res;
  f.sx = 0.5 * (ncol - 1) * res;
  f.sy = 0.5 * (nrow - 1) * res;
  float lo = h[0], hi = h[0];
  for (float v : h) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  f.z0 = lo;
  f.sz = std::max<double>(hi - lo, o.min_span);
  f.base = o.base;
  f.data.resize(static_cast<std::size_t>(nrow * ncol));
  for (int r = 0; r < f.nrow; ++r) {
    // hfield row r counts from the south; extended row er from the north
    const int er = f.nrow - 1 - r;
    const int mr = std::clamp(er - b, 0, R - 1);
    float* out = f.data.data() + static_cast<std::size_t>(r) * f.ncol;
    for (int c = 0; c < f.ncol; ++c) {
      const int mc = std::clamp(c - b, 0, C - 1);
      out[c] = static_cast<float>((h[static_cast<std::size_t>(mr) * C + mc] - f.z0) / f.sz);
    }
  }
  return f;
}

World::World(const ElevationMap& map, const RobotSpec& robot, const TerrainOptions& options)
    : robot_(robot), terrain_(make_height_field(map, options)) {
  install_mujoco_handlers();
  const HeightField& t = terrain_;
  const std::filesystem::path robot_path(robot_.file);
  // the world file "lives" next to the robot file, so that the robot's relative paths resolve
  const std::string world_name = (robot_path.parent_path() / "trg_world.xml").string();
  xml_ = "<mujoco model=\"trg_world\">\n"
         "  <size nconmax=\"200\" njmax=\"600\" nstack=\"300000\"/>\n"
         "  <asset>\n"
         "    <hfield name=\"trg_terrain\" nrow=\"" + std::to_string(t.nrow) + "\" ncol=\"" + std::to_string(t.ncol) +
         "\" size=\"" + fmt_num(t.sx) + " " + fmt_num(t.sy) + " " + fmt_num(t.sz) + " " + fmt_num(t.base) + "\"/>\n"
         "  </asset>\n"
         "  <worldbody>\n"
         "    <light name=\"trg_sun\" directional=\"true\" pos=\"0 0 10\" dir=\"0 0 -1\"/>\n"
         "    <geom name=\"trg_terrain\" type=\"hfield\" hfield=\"trg_terrain\" pos=\"" + fmt_num(t.cx) + " " + fmt_num(t.cy) +
         " " + fmt_num(t.z0) + "\" rgba=\"0.55 0.5 0.4 1\"/>\n"
         "  </worldbody>\n"
         "  <include file=\"" + robot_path.filename().string() + "\"/>\n"
         "</mujoco>\n";
  struct VfsDeleter {
    void operator()(mjVFS* v) const {
      mj_deleteVFS(v);
      delete v;
    }
  };
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), world_name.c_str(), static_cast<int>(xml_.size())) != 0)
    throw PhysicsError("MuJoCo: cannot make the world file in the virtual file system");
  const int id = mj_findFileVFS(vfs.get(), world_name.c_str());
  std::copy(xml_.begin(), xml_.end(), static_cast<char*>(vfs->filedata[id]));
  char err[1000] = "";
  model_.reset(mj_loadXML(world_name.c_str(), vfs.get(), err, sizeof err));
  if (!model_) throw PhysicsError("robot '" + robot_.file + "' in the world: " + err);
  mjModel* m = model_.get();
  const int hf = require_id(m, mjOBJ_HFIELD, "trg_terrain", "world");
  if (m->hfield_nrow[hf] != t.nrow || m->hfield_ncol[hf] != t.ncol) throw PhysicsError("world: height field size mismatch");
  std::copy(t.data.begin(), t.data.end(), m->hfield_data + m->hfield_adr[hf]);
  terrain_geom_ = require_id(m, mjOBJ_GEOM, "trg_terrain", "world");
  const std::string what = "robot '" + robot_.file + "'";
  trunk_body_ = require_id(m, mjOBJ_BODY, robot_.trunk, what + " trg_trunk");
  foot_index_.assign(m->ngeom, -1);
  for (const auto& g : robot_.feet) {
    const int gid = require_id(m, mjOBJ_GEOM, g, what + " trg_feet");
    foot_index_[gid] = static_cast<int>(feet_geoms_.size());
    feet_geoms_.push_back(gid);
  }
  fall_geom_.assign(m->ngeom, 0);
  for (const auto& bname : robot_.fall_bodies) {
    const int bid = require_id(m, mjOBJ_BODY, bname, what + " trg_fall");
    for (int g = 0; g < m->ngeom; ++g)
      if (m->geom_bodyid[g] == bid) fall_geom_[g] = 1;
  }
}

ModelPtr World::make_run_model(double friction) const {
  if (!(friction > 0) || !std::isfinite(friction)) throw std::invalid_argument("physics: friction must be > 0");
  ModelPtr m(mj_copyModel(nullptr, model_.get()));
  if (!m) throw PhysicsError("MuJoCo: cannot copy the model");
  // MuJoCo combines two geoms' friction with max(): every geom gets the run's sliding friction,
  // so that it is the one of every contact with the ground (torsional and rolling stay the robot's)
  for (int g = 0; g < m->ngeom; ++g) m->geom_friction[3 * g] = friction;
  return m;
}

}  // namespace trg::physics
