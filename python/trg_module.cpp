// The Python module `trg` (pybind11): maps from numpy arrays or files, parameters, graph build,
// save/load, planning, graph arrays and local updates. Arrays come out as numpy arrays; a map's
// heights are a view into the map (no copy).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>

#include "service/workers.hpp"
#include "trg/graph_file.hpp"
#include "trg/io.hpp"
#include "trg/load_map.hpp"
#include "trg/manager.hpp"
#include "trg/pointcloud.hpp"
#include "trg/trg.hpp"
#include "trg/zones_io.hpp"

namespace py = pybind11;
using namespace trg;

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

Point2 to_point(const py::sequence& s, const char* what) {
  if (py::len(s) != 2) throw py::value_error(std::string(what) + " must be (x, y)");
  const double x = s[0].cast<double>(), y = s[1].cast<double>();
  if (!std::isfinite(x) || !std::isfinite(y)) throw py::value_error(std::string(what) + " must be finite");
  return {x, y};
}

py::array_t<double> points_array(const std::vector<Point3>& pts) {
  py::array_t<double> a({static_cast<py::ssize_t>(pts.size()), static_cast<py::ssize_t>(3)});
  auto v = a.mutable_unchecked<2>();
  for (std::size_t k = 0; k < pts.size(); ++k) {
    v(k, 0) = pts[k].x;
    v(k, 1) = pts[k].y;
    v(k, 2) = pts[k].z;
  }
  return a;
}

ElevationMap map_from_array(const FloatArray& heights, double resolution, double x_min, std::optional<double> y_max) {
  if (heights.ndim() != 2) throw py::value_error("heights must be a 2D array (rows from north to south, columns from west to east)");
  const int rows = static_cast<int>(heights.shape(0)), cols = static_cast<int>(heights.shape(1));
  if (rows == 0 || cols == 0) throw py::value_error("heights is empty");
  if (!(resolution > 0.0) || !std::isfinite(resolution)) throw py::value_error("resolution must be a positive number of metres");
  if (!std::isfinite(x_min) || (y_max && !std::isfinite(*y_max))) throw py::value_error("x_min and y_max must be finite");
  std::vector<float> h(heights.data(), heights.data() + static_cast<std::size_t>(rows) * cols);
  for (float& z : h)
    if (!std::isfinite(z)) z = std::numeric_limits<float>::quiet_NaN();  // inf -> unknown, like files
  return ElevationMap(rows, cols, resolution, x_min, y_max ? *y_max : rows * resolution, std::move(h));
}

Params params_from_kwargs(const py::kwargs& kw) {
  Params p;
  for (const auto& item : kw) {
    const std::string key = item.first.cast<std::string>();
    bool found = false;
    for_each_param(p, [&](const char* name, auto& field) {
      if (key != name) return;
      found = true;
      using T = std::decay_t<decltype(field)>;
      try {
        field = item.second.cast<T>();
      } catch (const py::cast_error&) {
        throw py::type_error("parameter " + key + ": wrong type " + py::str(py::type::of(item.second)).cast<std::string>());
      }
    });
    if (!found) throw py::type_error("unknown parameter '" + key + "' (see trg.Params.names())");
  }
  p.validate();
  return p;
}

py::dict update_dict(const UpdateStats& s) {
  py::dict d;
  d["local_nodes"] = s.local_nodes;
  d["invalidated"] = s.invalidated;
  d["revalidated"] = s.revalidated;
  d["edges_checked"] = s.edges_checked;
  d["edges_removed"] = s.edges_removed;
  d["edges_added"] = s.edges_added;
  d["nodes_added"] = s.nodes_added;
  d["frontier"] = s.frontier;
  d["rooted"] = s.rooted;
  return d;
}

/// Thrown inside a long C++ call (GIL released) when Python's signal handlers raised, for
/// example KeyboardInterrupt on Ctrl-C; the Python error is set.
struct Interrupted {};

/// A build progress callback that runs Python's signal handlers every 50 ms or so, so that
/// Ctrl-C stops a long build within a fraction of a second instead of after it. Python runs
/// handlers in the main thread only; elsewhere the check costs a GIL round trip per 50 ms.
BuildProgress signal_check() {
  using Clock = std::chrono::steady_clock;
  auto next = std::make_shared<Clock::time_point>(Clock::now() + std::chrono::milliseconds(50));
  return [next](int, int) {
    const Clock::time_point now = Clock::now();
    if (now < *next) return;
    *next = now + std::chrono::milliseconds(50);
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) throw Interrupted{};
  };
}

/// Runs f(progress) with the GIL released; a signal handler's exception (KeyboardInterrupt)
/// during it is raised in Python.
template <class F>
auto interruptible(F&& f) {
  try {
    py::gil_scoped_release nogil;
    return f(signal_check());
  } catch (const Interrupted&) {
    throw py::error_already_set();
  }
}

/// A GraphManager for Python: every call holds its lock, taken with the GIL released (a build
/// under the lock may take the GIL to check for signals, so nobody waits for the lock holding
/// the GIL). Its graph and map are handed out as copies, which no later update can change.
struct PyManager {
  GraphManager manager;
  std::mutex mutex;
  PyManager(ElevationMap known, const Params& params) : manager(std::move(known), params) {}
  /// Runs f(manager) under the lock with the GIL released.
  template <class F>
  auto locked(F&& f) {
    py::gil_scoped_release nogil;
    std::lock_guard lock(mutex);
    return f(manager);
  }
};

/// A planner that keeps its graph and map alive (the C++ planner only refers to them). The C++
/// planner is thread-safe, so one PyPlanner serves any number of Python threads at once.
/// One field of every segment of a plan's PathRisk, as a numpy array.
py::array_t<double> segment_array(const PlanResult& r, double SegmentRisk::*field) {
  std::vector<double> v;
  v.reserve(r.risk.segments.size());
  for (const SegmentRisk& s : r.risk.segments) v.push_back(s.*field);
  return py::array_t<double>(v.size(), v.data());
}

struct PyPlanner {
  py::object graph_owner, map_owner, zones_owner;
  Planner planner;
  PyPlanner(py::object g, py::object m, const Params& p, py::object z)
      : graph_owner(std::move(g)), map_owner(std::move(m)), zones_owner(std::move(z)),
        planner(graph_owner.cast<const Graph&>(), map_owner.cast<const ElevationMap&>(), p,
                zones_owner.is_none() ? nullptr : &zones_owner.cast<const ZoneMask&>()) {}
};

// The ground method and the filter's options of load_map / map_from_points (None: the defaults).
void set_ground(io::PointCloudOptions& o, const std::optional<std::string>& ground, std::optional<double> window,
                std::optional<double> slope, std::optional<double> threshold, std::optional<double> max_threshold) {
  if (ground) o.ground_method = io::parse_ground_method(*ground);
  if (window) o.morphological.max_window = *window;
  if (slope) o.morphological.slope = *slope;
  if (threshold) o.morphological.initial_distance = *threshold;
  if (max_threshold) o.morphological.max_distance = *max_threshold;
}

}  // namespace

PYBIND11_MODULE(trg, m) {
  m.doc() = "trg: safe paths for ground robots on rough terrain (TRG-planner, RA-L 2025).\n\n"
            "Maps (ElevationMap, load_map, map_from_points), parameters (Params), graph building (build), graph files\n"
            "(Graph.save, load_graph), planning (Planner, plan) and graph management (GraphManager).\n\n"
            "Threads: every object may be shared by several Python threads. Long calls (build, plan, update, loading)\n"
            "release the GIL and run in parallel; one Planner serves concurrent plan() calls (each has its own search\n"
            "state); a GraphManager serialises its calls and hands out copies of its graph and map. Graph, PlanResult\n"
            "and Params values are not changed by the module once made. The one exception is ElevationMap.heights, a\n"
            "writable numpy view: like any numpy array, do not write it while another thread uses the map.\n"
            "Ctrl-C stops a long build within a fraction of a second (KeyboardInterrupt).";
  py::register_exception<io::IoError>(m, "IoError", PyExc_OSError);
  py::register_exception<io::MapOptionError>(m, "MapOptionError", PyExc_ValueError);  // tried before IoError's
  py::register_exception<io::PointCloudOptionError>(m, "PointCloudOptionError", PyExc_ValueError);
  py::register_exception<ParamError>(m, "ParamError", PyExc_ValueError);

  // ---- maps -------------------------------------------------------------------------------
  py::class_<ElevationMap>(m, "ElevationMap",
                           "A 2.5D elevation map: heights [m] on a square grid, row 0 at the north edge, NaN = unknown.")
      .def(py::init(&map_from_array), py::arg("heights"), py::arg("resolution"), py::arg("x_min") = 0.0,
           py::arg("y_max") = py::none(),
           "Map from a 2D array of heights (rows from north to south; copied). The north-west corner is at (x_min, y_max);\n"
           "y_max defaults to rows * resolution, so that the map covers [x_min, x_min + cols res] x [0, rows res].\n"
           "NaN and inf are unknown cells.")
      .def_property_readonly("rows", &ElevationMap::rows, "Number of rows (north to south).")
      .def_property_readonly("cols", &ElevationMap::cols, "Number of columns (west to east).")
      .def_property_readonly("resolution", &ElevationMap::resolution, "Cell size [m].")
      .def_property_readonly("x_min", &ElevationMap::x_min, "West edge [m].")
      .def_property_readonly("x_max", &ElevationMap::x_max, "East edge [m].")
      .def_property_readonly("y_min", &ElevationMap::y_min, "South edge [m].")
      .def_property_readonly("y_max", &ElevationMap::y_max, "North edge [m].")
      .def_property_readonly("extent", [](const ElevationMap& e) { return py::make_tuple(e.x_min(), e.x_max(), e.y_min(), e.y_max()); },
                             "(x_min, x_max, y_min, y_max), as matplotlib's imshow(extent=...) takes it.")
      .def_property_readonly("known_count", &ElevationMap::known_count, "Number of cells with a height.")
      .def_property_readonly(
          "heights",
          [](py::object self) {
            ElevationMap& e = self.cast<ElevationMap&>();
            return py::array_t<float>({e.rows(), e.cols()}, {static_cast<py::ssize_t>(e.cols() * sizeof(float)), static_cast<py::ssize_t>(sizeof(float))},
                                      e.heights().data(), self);
          },
          "The heights as a (rows, cols) float32 array: a writable view into the map, not a copy (do not write it\n"
          "while another thread plans or builds on this map).")
      .def("height_at", [](const ElevationMap& e, double x, double y) { return e.height_at({x, y}); }, py::arg("x"), py::arg("y"),
           "Height of the cell holding (x, y); NaN when unknown or off the map.")
      .def("__repr__", [](const ElevationMap& e) {
        return "<trg.ElevationMap " + std::to_string(e.cols()) + " x " + std::to_string(e.rows()) + " cells at " +
               std::to_string(e.resolution()) + " m>";
      });

  m.def(
      "load_map",
      [](const std::string& path, std::optional<double> resolution, std::optional<std::pair<double, double>> z_range,
         std::optional<int> min_points, std::optional<double> ground_quantile, std::optional<int> fill_holes,
         std::optional<int> band, std::optional<std::string> ground, std::optional<double> ground_window,
         std::optional<double> ground_slope, std::optional<double> ground_threshold, std::optional<double> ground_max_threshold) {
        io::MapLoadOptions o;  // the front door's rules (trg/load_map.hpp), as for the trg command
        o.resolution = resolution;
        o.z_range = z_range;
        o.band = band;
        if (min_points) o.cloud.min_points = *min_points;
        if (ground_quantile) o.cloud.ground_quantile = *ground_quantile;
        if (fill_holes) o.cloud.fill_holes = *fill_holes;
        set_ground(o.cloud, ground, ground_window, ground_slope, ground_threshold, ground_max_threshold);
        py::gil_scoped_release nogil;
        return io::load_map(path, o).map;
      },
      py::arg("path"), py::arg("resolution") = py::none(), py::arg("z_range") = py::none(), py::arg("min_points") = py::none(),
      py::arg("ground_quantile") = py::none(), py::arg("fill_holes") = py::none(), py::arg("band") = py::none(),
      py::arg("ground") = py::none(), py::arg("ground_window") = py::none(), py::arg("ground_slope") = py::none(),
      py::arg("ground_threshold") = py::none(), py::arg("ground_max_threshold") = py::none(),
      "Loads a map as the trg command does: a GeoTIFF or any raster GDAL reads, or a .pcd/.ply point cloud.\n"
      "resolution: the cell size [m]; required for point clouds and rasters without a geotransform (PNG heightmaps),\n"
      "and a georeferenced raster is resampled to it (GDAL, bilinear, georeference kept). z_range=(zmin, zmax): the\n"
      "heights an 8/16-bit image's value range stands for (required for such an image without a geotransform).\n"
      "band: the raster band to read (default 1). min_points, ground_quantile, fill_holes, ground and the\n"
      "ground_* filter options as in map_from_points\n"
      "(None: the library's defaults). Raises trg.MapOptionError (a ValueError) naming the option that does not\n"
      "fit the file, trg.PointCloudOptionError (a ValueError) naming a point-cloud option out of range (checked\n"
      "before the file is read) or a min_points no cell reaches (saying what to set), trg.IoError naming the file\n"
      "and the problem otherwise (also for a raster with no known height).");

  m.def(
      "map_from_points",
      [](const DoubleArray& xyz, double resolution, int min_points, double ground_quantile, int fill_holes,
         std::optional<std::string> ground, std::optional<double> ground_window, std::optional<double> ground_slope,
         std::optional<double> ground_threshold, std::optional<double> ground_max_threshold) {
        if (xyz.ndim() != 2 || xyz.shape(1) != 3) throw py::value_error("points must be an N x 3 array of x, y, z");
        io::PointCloudOptions o;
        o.resolution = resolution;
        o.min_points = min_points;
        o.ground_quantile = ground_quantile;
        o.fill_holes = fill_holes;
        set_ground(o, ground, ground_window, ground_slope, ground_threshold, ground_max_threshold);
        py::gil_scoped_release nogil;
        return io::elevation_from_points(xyz.data(), static_cast<std::size_t>(xyz.shape(0)), o);
      },
      py::arg("points"), py::arg("resolution"), py::arg("min_points") = 0, py::arg("ground_quantile") = 0.1,
      py::arg("fill_holes") = 0, py::arg("ground") = py::none(), py::arg("ground_window") = py::none(),
      py::arg("ground_slope") = py::none(), py::arg("ground_threshold") = py::none(), py::arg("ground_max_threshold") = py::none(),
      "Elevation map from an N x 3 point array (read in place when it is float64 and C-contiguous), as the trg\n"
      "command makes one from a cloud (docs/pointclouds.md). ground: 'morphological' (default; a progressive\n"
      "morphological filter drops points above the ground of their neighbourhood: canopy, roofs, overhangs) or\n"
      "'quantile' (every point of a cell). ground_window [m, default 2], ground_slope [rise/run, 1],\n"
      "ground_threshold [m, 0.15], ground_max_threshold [m, 0.5]: the filter's largest window, slope, first and\n"
      "largest height threshold (None: the defaults). A cell's height is the ground_quantile quantile of its ground\n"
      "points; cells with fewer than min_points of them are unknown (0: from the density, 1 up to 11 points in\n"
      "the median cell, then 2, 3 from 12); unknown holes up to fill_holes cells across are filled. Raises\n"
      "trg.PointCloudOptionError (a ValueError) naming the option out of range.");

  // ---- parameters ---------------------------------------------------------------------------
  py::class_<Params> params(m, "Params",
                            "Planner parameters (names and defaults of the paper's Table I, plus construction knobs).\n"
                            "Params(r_robot=0.3, safety_factor=3.0, ...); unknown names raise TypeError, values out of range\n"
                            "trg.ParamError (a ValueError) naming the field.");
  params.def(py::init(&params_from_kwargs))
      .def_static(
          "from_yaml",
          [](const std::string& path) {
            std::vector<std::string> warnings;
            Params p = io::load_params_yaml(path, &warnings);
            for (const auto& w : warnings) PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1);
            return p;
          },
          py::arg("path"), "Parameters from a YAML file (config/default.yaml layout); unknown keys give a warning.")
      .def_static(
          "names",
          [] {
            std::vector<std::string> n;
            const Params defaults;
            for_each_param(defaults, [&](const char* name, const auto&) { n.emplace_back(name); });
            return n;
          },
          "The parameter names.")
      .def("validate", &Params::validate, "Raises trg.ParamError naming the first field out of range.")
      .def("to_dict",
           [](const Params& p) {
             py::dict d;
             for_each_param(p, [&](const char* name, const auto& v) { d[name] = v; });
             return d;
           },
           "The parameters as a dict.")
      .def("__repr__", [](const Params& p) {
        std::string s = "trg.Params(";
        bool first = true;
        for_each_param(p, [&](const char* name, const auto& v) {
          const std::string value = py::str(py::repr(py::cast(v)));
          s += (first ? "" : ", ") + std::string(name) + "=" + value;
          first = false;
        });
        return s + ")";
      });
  // one property per field, from the same list the YAML loader uses
  {
    static const Params probe;
    for_each_param(probe, [&](const char* name, const auto& field) {
      using T = std::decay_t<decltype(field)>;
      const std::ptrdiff_t offset = reinterpret_cast<const char*>(&field) - reinterpret_cast<const char*>(&probe);
      params.def_property(
          name, [offset](const Params& p) { return *reinterpret_cast<const T*>(reinterpret_cast<const char*>(&p) + offset); },
          [offset](Params& p, T v) { *reinterpret_cast<T*>(reinterpret_cast<char*>(&p) + offset) = v; },
          (std::string("parameter ") + name + " (see include/trg/params.hpp)").c_str());
    });
  }

  // ---- graph --------------------------------------------------------------------------------
  py::class_<Graph>(m, "Graph", "A Traversal Risk Graph: nodes (standable circles) and edges with length d and risk w.")
      .def_property_readonly("node_count", &Graph::node_count)
      .def_property_readonly("edge_count", &Graph::live_edge_count, "Number of live edges.")
      .def_property_readonly("nodes", [](const Graph& g) {
        std::vector<Point3> p;
        p.reserve(g.node_count());
        for (const Node& n : g.nodes()) p.push_back(n.p);
        return points_array(p);
      }, "Node positions, an N x 3 float64 array (a copy).")
      .def_property_readonly("states", [](const Graph& g) {
        py::array_t<std::uint8_t> a(g.node_count());
        auto v = a.mutable_unchecked<1>();
        for (int i = 0; i < g.node_count(); ++i) v(i) = static_cast<std::uint8_t>(g.node(i).state);
        return a;
      }, "Node states, uint8: 0 valid, 1 invalid, 2 frontier.")
      .def_property_readonly("edges", [](const Graph& g) {
        py::array_t<std::int32_t> a({static_cast<py::ssize_t>(g.live_edge_count()), static_cast<py::ssize_t>(2)});
        auto v = a.mutable_unchecked<2>();
        py::ssize_t k = 0;
        for (const Edge& e : g.edges())
          if (e.alive) {
            v(k, 0) = e.a;
            v(k, 1) = e.b;
            ++k;
          }
        return a;
      }, "Live edges as an E x 2 int32 array of node indices (same order as weights and lengths).")
      .def_property_readonly("weights", [](const Graph& g) {
        py::array_t<double> a(g.live_edge_count());
        auto v = a.mutable_unchecked<1>();
        py::ssize_t k = 0;
        for (const Edge& e : g.edges())
          if (e.alive) v(k++) = e.w;
        return a;
      }, "Edge risk weights w in [0, 1] (eq. 4).")
      .def_property_readonly("lengths", [](const Graph& g) {
        py::array_t<double> a(g.live_edge_count());
        auto v = a.mutable_unchecked<1>();
        py::ssize_t k = 0;
        for (const Edge& e : g.edges())
          if (e.alive) v(k++) = e.d;
        return a;
      }, "Edge lengths d [m].")
      .def("save", [](const Graph& g, const std::string& path, const Params& p, const ElevationMap& map) { io::save_graph(path, g, p, map); },
           py::arg("path"), py::arg("params"), py::arg("map"),
           "Saves the graph with its parameters and the map's signature (docs/graph-file.md).")
      .def("__repr__", [](const Graph& g) {
        return "<trg.Graph " + std::to_string(g.node_count()) + " nodes, " + std::to_string(g.live_edge_count()) + " edges>";
      });

  m.def(
      "build",
      [](const ElevationMap& map, const py::sequence& start, std::optional<Params> params, int threads,
         const ZoneMask* zones) {
        const Params p = params ? *params : Params{};
        const Point2 s = to_point(start, "start");
        if (threads < 0 || threads > 256) throw py::value_error("threads must lie in [0, 256] (0: one per core)");
        BuildResult r = interruptible([&](const BuildProgress& progress) {
          service::WorkerPool pool(threads);
          const Parallel parallel = pool.parallel();
          return GraphBuilder(map, p, zones).build(s, progress, &parallel);
        });
        if (r.status != BuildStatus::Ok)
          throw py::value_error("cannot build the graph from (" + std::to_string(s.x) + ", " + std::to_string(s.y) +
                                "): " + to_string(r.status));
        return std::move(r.graph);
      },
      py::arg("map"), py::arg("start"), py::arg("params") = py::none(), py::arg("threads") = 0, py::arg("zones") = py::none(),
      "Builds the graph by wavefront sampling from start (Sec. III-B) on `threads` threads (0: one per core; the graph\n"
      "is the same for any number). Raises ValueError when it cannot start there; Ctrl-C raises KeyboardInterrupt\n"
      "within a fraction of a second.");

  m.def(
      "load_graph",
      [](const std::string& path, const ElevationMap* map, bool allow_map_mismatch) {
        io::GraphFile f = [&] {
          py::gil_scoped_release nogil;
          return io::load_graph(path);
        }();
        for (const auto& w : f.warnings) PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1);
        if (map) {
          io::MapFit fit;
          {
            py::gil_scoped_release nogil;
            fit = io::fit_graph_to_map(f, *map, allow_map_mismatch, path);
          }
          if (!fit.same_map) {
            const std::string what = "graph '" + path + "' was built on another map (" + fit.mismatch + "); re-checked on this one: " +
                                     std::to_string(fit.recheck.nodes_dropped) + " nodes and " +
                                     std::to_string(fit.recheck.edges_dropped) + " edges dropped";
            PyErr_WarnEx(PyExc_UserWarning, what.c_str(), 1);
          }
        }
        return py::make_tuple(std::move(f.graph), f.params);
      },
      py::arg("path"), py::arg("map") = nullptr, py::arg("allow_map_mismatch") = false,
      "Loads a graph file: returns (graph, params). With map, the graph must have been built on that map (its\n"
      "signature is in the file): another map raises trg.IoError naming both, unless allow_map_mismatch=True, which\n"
      "re-checks every node and edge on map and drops what fails there (with a warning saying how many). Raises\n"
      "trg.IoError for anything but an intact graph file.");

  // ---- planning -----------------------------------------------------------------------------
  py::class_<PlanResult>(m, "PlanResult", "The answer to a planning request.")
      .def_property_readonly("found", &PlanResult::found)
      .def_property_readonly("status", [](const PlanResult& r) { return std::string(to_string(r.status)); },
                             "'found', or why not: 'goal_not_on_graph', 'start_off_map', ... (the same names as the CLI's JSON, HTTP and ROS)")
      .def_readonly("message", &PlanResult::message)
      .def_property_readonly("path", [](const PlanResult& r) { return points_array(r.path.points); }, "Waypoints, N x 3.")
      .def_property_readonly("smoothed", [](const PlanResult& r) { return points_array(r.smoothed); }, "The smoothed path, M x 3.")
      .def_property_readonly("segment_w", [](const PlanResult& r) { return py::array_t<double>(r.path.segment_w.size(), r.path.segment_w.data()); },
                             "Risk of each path segment.")
      .def_property_readonly("length", [](const PlanResult& r) { return r.metrics.length; }, "L_path [m].")
      .def_property_readonly("normalised_risk", [](const PlanResult& r) { return r.metrics.normalised_risk; }, "W = risk sum / L_path.")
      .def_property_readonly("risk_sum", [](const PlanResult& r) { return r.metrics.risk_sum; })
      .def_readonly("cost", &PlanResult::cost, "eq. 7 cost of the path.")
      .def_readonly("expanded", &PlanResult::expanded, "Nodes taken from the A* open list.")
      .def_property_readonly("segment_r_lon", [](const PlanResult& r) { return segment_array(r, &SegmentRisk::r_lon); },
                             "Per segment of the path: R_lon of its ellipse (eq. 4).")
      .def_property_readonly("segment_r_lat", [](const PlanResult& r) { return segment_array(r, &SegmentRisk::r_lat); },
                             "Per segment: R_lat.")
      .def_property_readonly("segment_risk", [](const PlanResult& r) { return segment_array(r, &SegmentRisk::w); },
                             "Per segment: w = gamma R_lon + (1 - gamma) R_lat over its ellipse.")
      .def_property_readonly("segment_slope_deg", [](const PlanResult& r) { return segment_array(r, &SegmentRisk::slope_deg); },
                             "Per segment: the slope of the ground under it [deg].")
      .def_property_readonly("segment_avoid", [](const PlanResult& r) { return segment_array(r, &SegmentRisk::avoid); },
                             "Per segment: the avoid factor by the share of it inside avoid zones.")
      .def_property_readonly("segment_zone", [](const PlanResult& r) {
             std::vector<std::string> z;
             for (const SegmentRisk& s : r.risk.segments) z.emplace_back(to_string(s.zone));
             return z;
           }, "Per segment: the zone it crosses, 'none', 'avoid' or 'forbidden'.")
      .def_property_readonly("node_margin", [](const PlanResult& r) {
             return py::array_t<double>(r.risk.node_margin.size(), r.risk.node_margin.data());
           }, "Per path point: the stability margin h_max - max |h - median| of its circle [m] (NaN: nothing known).")
      .def("__repr__", [](const PlanResult& r) {
        return r.found() ? "<trg.PlanResult found, " + std::to_string(r.metrics.length) + " m, W " + std::to_string(r.metrics.normalised_risk) + ">"
                         : "<trg.PlanResult " + std::string(to_string(r.status)) + ">";
      });

  // ---- zones (issue 16) ------------------------------------------------------------------------
  py::class_<ZoneMask>(m, "ZoneMask", "Keep-out zones, allowed areas and avoid zones on a map's grid (load_zones).")
      .def(py::init([](const ElevationMap& map) { return ZoneMask(map); }), py::arg("map"), "No zones, on the map's grid.")
      .def("mark", [](ZoneMask& z, int row, int col, const std::string& kind, float factor) {
             const ZoneKind k = kind == "keep_out" ? ZoneKind::KeepOut : kind == "allowed" ? ZoneKind::Allowed
                                : kind == "avoid"  ? ZoneKind::Avoid
                                                   : throw py::value_error("kind must be 'keep_out', 'allowed' or 'avoid', not '" + kind + "'");
             try {
               z.mark(row, col, k, factor);
             } catch (const std::invalid_argument& e) {
               throw py::value_error(e.what());
             }
           }, py::arg("row"), py::arg("col"), py::arg("kind"), py::arg("factor") = 0.0f)
      .def_property_readonly("empty", &ZoneMask::empty)
      .def_property_readonly("keep_out_cells", &ZoneMask::keep_out_cells)
      .def_property_readonly("allowed_cells", &ZoneMask::allowed_cells)
      .def_property_readonly("avoid_cells", &ZoneMask::avoid_cells)
      .def_property_readonly("signature", &ZoneMask::signature, "64-bit signature (graph files record it); 0 for no zones.")
      .def("forbidden", &ZoneMask::forbidden, py::arg("row"), py::arg("col"));
  m.def(
      "load_zones",
      [](const ElevationMap& map, const std::vector<std::string>& keep_out, const std::vector<std::string>& allowed_area,
         const std::vector<std::pair<std::string, double>>& avoid, std::optional<std::string> crs_from) {
        std::vector<io::ZoneFile> files;
        for (const auto& f : keep_out) files.push_back({ZoneKind::KeepOut, f, 0.0});
        for (const auto& f : allowed_area) files.push_back({ZoneKind::Allowed, f, 0.0});
        for (const auto& [f, factor] : avoid) files.push_back({ZoneKind::Avoid, f, factor});
        const io::Crs crs = crs_from ? io::read_crs(*crs_from) : io::Crs{};
        py::gil_scoped_release nogil;
        return io::load_zones(map, crs, files);
      },
      py::arg("map"), py::arg("keep_out") = std::vector<std::string>{}, py::arg("allowed_area") = std::vector<std::string>{},
      py::arg("avoid") = std::vector<std::pair<std::string, double>>{}, py::arg("crs_from") = py::none(),
      "Zone files (GeoJSON polygons or raster masks) on the map's grid, as trg plan --keep-out/--allowed-area/--avoid:\n"
      "avoid is a list of (file, factor). crs_from: the map file whose CRS lon/lat polygons are transformed into\n"
      "(default: none, polygons in map metres). Raises trg.IoError naming the file and the problem.");

  py::class_<PyPlanner>(m, "Planner", "A* on the risk-weighted cost (eq. 7). Keeps its graph and map alive.")
      .def(py::init([](py::object graph, py::object map, std::optional<Params> params, py::object zones) {
             graph.cast<const Graph&>();
             map.cast<const ElevationMap&>();
             if (!zones.is_none()) zones.cast<const ZoneMask&>();
             return std::make_unique<PyPlanner>(graph, map, params ? *params : Params{}, zones);
           }),
           py::arg("graph"), py::arg("map"), py::arg("params") = py::none(), py::arg("zones") = py::none(),
           "zones: the ZoneMask the graph was built with (start and goal are joined to the graph under them).")
      .def(
          "plan",
          [](PyPlanner& p, const py::sequence& start, const py::sequence& goal, std::optional<double> safety) {
            const Point2 s = to_point(start, "start"), g = to_point(goal, "goal");
            py::gil_scoped_release nogil;
            return safety ? p.planner.plan(s, g, *safety) : p.planner.plan(s, g);
          },
          py::arg("start"), py::arg("goal"), py::arg("safety") = py::none(),
          "Plans from start to goal (x, y) [m] with safety factor Gamma (default: the parameters'). A failed plan is a\n"
          "PlanResult with found == False and a status, not an exception.");

  m.def(
      "plan",
      [](const ElevationMap& map, const py::sequence& start, const py::sequence& goal, std::optional<Params> params,
         std::optional<double> safety, const ZoneMask* zones) {
        const Params p = params ? *params : Params{};
        const Point2 s = to_point(start, "start"), g = to_point(goal, "goal");
        return interruptible([&](const BuildProgress& progress) {
          const BuildResult b = GraphBuilder(map, p, zones).build(s, progress);
          if (b.status != BuildStatus::Ok) {
            PlanResult r;
            r.status = PlanStatus::StartNotStandable;
            r.message = std::string("cannot build the graph from the start: ") + to_string(b.status);
            return r;
          }
          const Planner planner(b.graph, map, p, zones);
          return safety ? planner.plan(s, g, *safety) : planner.plan(s, g);
        });
      },
      py::arg("map"), py::arg("start"), py::arg("goal"), py::arg("params") = py::none(), py::arg("safety") = py::none(),
      py::arg("zones") = py::none(),
      "Builds the graph from start and plans to goal in one call.");

  // ---- graph management -----------------------------------------------------------------------
  py::class_<PyManager>(m, "GraphManager",
                        "Keeps the graph of a robot that sees its terrain through a moving local window (Sec. III-C).\n"
                        "Safe to share between threads: its calls take turns.")
      .def(py::init([](ElevationMap known, const Params& params) { return std::make_unique<PyManager>(std::move(known), params); }),
           py::arg("known"), py::arg("params"),
           "known: the terrain known at the start (all NaN for none, the full map for a prebuilt one); copied.")
      .def(
          "build_from",
          [](PyManager& g, const py::sequence& start) {
            const Point2 s = to_point(start, "start");
            try {
              return std::string(to_string(g.locked([&](GraphManager& m) { return m.build_from(s, signal_check()); })));
            } catch (const Interrupted&) {
              throw py::error_already_set();
            }
          },
          py::arg("start"),
          "Builds the global graph on the known terrain from start; returns the build status ('ok', ...). Ctrl-C raises\n"
          "KeyboardInterrupt and leaves the graph as it was.")
      .def("adopt", [](PyManager& g, const Graph& graph) { g.locked([&](GraphManager& m) { m.adopt(graph); }); }, py::arg("graph"),
           "Starts from a prebuilt graph (copied), e.g. from load_graph.")
      .def(
          "update",
          [](PyManager& g, const ElevationMap& local, const py::sequence& robot) {
            const Point2 r = to_point(robot, "robot");
            return g.locked([&](GraphManager& m) { return m.update(local, r); });
          },
          py::arg("local"), py::arg("robot"),
          "Integrates a local measurement (a map on the same grid) and runs one management step around the robot;\n"
          "returns the UpdateStats (invalidated, edges_removed, nodes_added, frontier, ...; .to_dict()).")
      .def(
          "set_zones",
          [](PyManager& g, const ZoneMask& zones) {
            return g.locked([&](GraphManager& m) {
              try {
                return m.set_zones(zones);
              } catch (const std::invalid_argument& e) {
                throw ParamError(e.what());
              }
            });
          },
          py::arg("zones"),
          "Sets the zones (a ZoneMask on the map's grid; an empty one clears them) and re-checks only where they\n"
          "changed; returns the UpdateStats (invalidated, revalidated, edges_removed, edges_added).")
      .def_property_readonly("graph", [](PyManager& g) { return g.locked([](GraphManager& m) { return Graph(m.graph()); }); },
                             "A copy of the graph as it is now (later updates do not change it).")
      .def_property_readonly("map", [](PyManager& g) { return g.locked([](GraphManager& m) { return ElevationMap(m.map()); }); },
                             "A copy of the known terrain as it is now.")
      .def("frontier_nodes", [](PyManager& g) { return g.locked([](GraphManager& m) { return m.frontier_nodes(); }); },
           "Indices of frontier nodes (eq. 5).");

  py::class_<UpdateStats>(m, "UpdateStats", "Counts of one management step.")
      .def_readonly("local_nodes", &UpdateStats::local_nodes)
      .def_readonly("invalidated", &UpdateStats::invalidated)
      .def_readonly("revalidated", &UpdateStats::revalidated)
      .def_readonly("edges_checked", &UpdateStats::edges_checked)
      .def_readonly("edges_removed", &UpdateStats::edges_removed)
      .def_readonly("edges_added", &UpdateStats::edges_added)
      .def_readonly("nodes_added", &UpdateStats::nodes_added)
      .def_readonly("frontier", &UpdateStats::frontier)
      .def_readonly("rooted", &UpdateStats::rooted)
      .def("to_dict", &update_dict);

  m.attr("__version__") = TRG_VERSION;
}
