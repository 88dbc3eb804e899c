// trg_ground_bench: how well each ground method gives back a terrain from a point cloud made of
// it, across densities and amounts of canopy (docs/pointclouds.md has the table this prints).
//
// For each bundled DEM (read with trg::io::load_raster), points per cell d and canopy share c:
//   - ground: d points per known cell at uniform positions in the cell, z on the bilinear surface
//     between cell centres, then Gaussian noise (sigma 1 cm in z, 5 mm in x and y);
//   - trees: disks of radius 1-2.5 m, 1.5 d points per cell of crown at 0.5-5 m above the ground;
//     under a tree half of the ground points are kept (the crown hides the rest);
//   - overhangs: rectangles of 0.8-2 m a side, a slab 1-2.5 m above the ground with 2 d points per
//     cell; under it one ground point in five is kept;
//   - trees take 3/4 of the c % of points above the ground, overhangs 1/4.
// Every map is made on the DEM's grid (bounds = the DEM's box) and compared cell by cell with the
// DEM: median and 99th percentile of |height error| over the cells known in both, the share of
// the DEM's known cells that are known, and the node count of a graph built with
// trg::GraphBuilder from the same start as on the DEM. Deterministic: one seed (--seed) fixes
// every cloud. The robot starts in the open: no clump within 1 m of the start.
//
//   trg_ground_bench [--maps olinda,luxembourg] [--densities 1,2,5,20] [--canopy 0,2,5,10]
//                    [--methods old,quantile,morph,pcl] [--seed N] [--no-graph] [--csv FILE]
//
// Methods: old = Quantile with min_points 3 (trg's command-line default before the filter);
// quantile = Quantile with min_points from the density; morph = Morphological (the defaults);
// pcl = PCL's ApproximateProgressiveMorphologicalFilter with the same parameters (on its own
// grid, float coordinates), its ground points then mapped like quantile (needs PCL).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#ifdef TRG_HAVE_PCL_SEGMENTATION
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/approximate_progressive_morphological_filter.h>
#endif

#include "trg/io.hpp"
#include "trg/pointcloud.hpp"
#include "trg/trg.hpp"
#include "dem_surface.hpp"
#include "trg/atomic_file.hpp"

using namespace trg;

namespace {


// the terrain surface the clouds are sampled from (tests/dem_surface.hpp)
using trg_test::dem_surface;

struct Cloud {
  std::vector<double> xyz;
  std::size_t ground = 0, above = 0;
};

Cloud make_cloud(const ElevationMap& m, int density, double canopy_percent, Point2 start, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> nz(0.0, 0.01), nxy(0.0, 0.005);
  const double res = m.resolution(), cell_area = res * res;
  const std::size_t known = m.known_count();
  Cloud cloud;
  cloud.xyz.reserve(static_cast<std::size_t>(3 * known * density * (1.0 + canopy_percent / 90.0)));
  // the clumps, and what each cell lies under (0 open, 1 tree, 2 overhang)
  std::vector<std::uint8_t> under(static_cast<std::size_t>(m.rows()) * m.cols(), 0);
  const double budget = canopy_percent / (100.0 - canopy_percent) * static_cast<double>(known) * density;
  const auto random_known_point = [&]() {
    for (;;) {
      const Point2 p{m.x_min() + unit(rng) * (m.x_max() - m.x_min()), m.y_min() + unit(rng) * (m.y_max() - m.y_min())};
      if (!std::isnan(m.height_at(p)) && std::hypot(p.x - start.x, p.y - start.y) > 3.5) return p;
    }
  };
  const auto add = [&](double x, double y, double z) {
    x += nxy(rng), y += nxy(rng), z += nz(rng);
    cloud.xyz.insert(cloud.xyz.end(), {x, y, z});
  };
  const auto mark = [&](const Box& b, const std::function<bool(Point2)>& inside, std::uint8_t what) {
    const Cell c0 = m.cell_of({b.x0, b.y1}), c1 = m.cell_of({b.x1, b.y0});
    for (int r = std::max(0, c0.row); r <= std::min(m.rows() - 1, c1.row); ++r)
      for (int c = std::max(0, c0.col); c <= std::min(m.cols() - 1, c1.col); ++c)
        if (inside(m.center_of({r, c}))) under[static_cast<std::size_t>(r) * m.cols() + c] = what;
  };
  double trees = 0.0;
  while (trees < 0.75 * budget) {
    const Point2 o = random_known_point();
    const double rad = 1.0 + 1.5 * unit(rng);
    const auto n = static_cast<std::size_t>(1.5 * density * M_PI * rad * rad / cell_area);
    for (std::size_t k = 0; k < n; ++k) {
      const double a = 2 * M_PI * unit(rng), d = rad * std::sqrt(unit(rng));
      const double x = o.x + d * std::cos(a), y = o.y + d * std::sin(a), g = dem_surface(m, x, y);
      if (std::isnan(g)) continue;
      add(x, y, g + 0.5 + 4.5 * unit(rng));
      ++cloud.above;
    }
    mark(Box::around(o, rad), [&](Point2 p) { return std::hypot(p.x - o.x, p.y - o.y) <= rad; }, 1);
    trees += static_cast<double>(n);
  }
  double slabs = 0.0;
  while (slabs < 0.25 * budget) {
    const Point2 o = random_known_point();
    const double hx = 0.4 + 0.6 * unit(rng), hy = 0.4 + 0.6 * unit(rng), up = 1.0 + 1.5 * unit(rng);
    const auto n = static_cast<std::size_t>(2.0 * density * 4 * hx * hy / cell_area);
    for (std::size_t k = 0; k < n; ++k) {
      const double x = o.x + hx * (2 * unit(rng) - 1), y = o.y + hy * (2 * unit(rng) - 1), g = dem_surface(m, x, y);
      if (std::isnan(g)) continue;
      add(x, y, g + up);
      ++cloud.above;
    }
    mark({o.x - hx, o.y - hy, o.x + hx, o.y + hy}, [](Point2) { return true; }, 2);
    slabs += static_cast<double>(n);
  }
  // the ground
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) {
      if (std::isnan(m.at(r, c))) continue;
      const std::uint8_t u = under[static_cast<std::size_t>(r) * m.cols() + c];
      const double keep = u == 0 ? 1.0 : u == 1 ? 0.5 : 0.2;
      const double x0 = m.x_min() + c * res, y0 = m.y_max() - (r + 1) * res;
      for (int k = 0; k < density; ++k) {
        const double x = x0 + unit(rng) * res, y = y0 + unit(rng) * res;
        const bool kept = unit(rng) < keep;
        const double g = dem_surface(m, x, y);
        if (!kept || std::isnan(g)) continue;
        add(x, y, g);
        ++cloud.ground;
      }
    }
  return cloud;
}

double quantile_of(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const std::size_t k = static_cast<std::size_t>(std::floor(q * (v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

struct Score {
  double median = NAN, p99 = NAN, known = 0.0;
  int nodes = 0;
  std::string build = "-";
};

Score score(const ElevationMap& truth, const ElevationMap& m, const Params& p, Point2 start, bool graph) {
  Score s;
  std::vector<double> err;
  std::size_t truth_known = 0;
  for (int r = 0; r < truth.rows(); ++r)
    for (int c = 0; c < truth.cols(); ++c) {
      const float t = truth.at(r, c);
      if (std::isnan(t)) continue;
      ++truth_known;
      const float h = m.at(r, c);
      if (!std::isnan(h)) err.push_back(std::abs(static_cast<double>(h) - t));
    }
  s.median = quantile_of(err, 0.5);
  s.p99 = quantile_of(err, 0.99);
  s.known = static_cast<double>(err.size()) / static_cast<double>(truth_known);
  if (graph) {
    const BuildResult b = GraphBuilder(m, p).build(start);
    s.nodes = b.graph.node_count();
    switch (b.status) {
      case BuildStatus::Ok: s.build = "ok"; break;
      case BuildStatus::StartOffMap: s.build = "start off the map"; break;
      case BuildStatus::StartUnknown: s.build = "start unknown"; break;
      case BuildStatus::StartNotStandable: s.build = "start not standable"; break;
    }
  }
  return s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A start from which the DEM's graph is big: the first of a spiral of candidates round the
// centre where the robot stands with a margin (every height within 0.6 h_max of the median) and
// whose build is Ok with over 1000 nodes.
Point2 find_start(const ElevationMap& m, const Params& p) {
  Params strict = p;
  strict.h_max *= 0.6;
  const GraphBuilder margin(m, strict);
  const Point2 centre{(m.x_min() + m.x_max()) / 2, (m.y_min() + m.y_max()) / 2};
  for (int ring = 0; ring < 40; ++ring)
    for (int k = 0; k < std::max(1, 8 * ring); ++k) {
      const double a = 2 * M_PI * k / std::max(1, 8 * ring);
      const Point2 s{centre.x + ring * std::cos(a), centre.y + ring * std::sin(a)};
      if (!m.contains(s) || std::isnan(m.height_at(s)) || !margin.risk().evaluate_node(s).stable) continue;
      const BuildResult b = GraphBuilder(m, p).build(s);
      if (b.status == BuildStatus::Ok && b.graph.node_count() > 1000) return s;
    }
  return centre;
}

}  // namespace

namespace {
int run(const std::vector<std::string>& maps, const std::vector<int>& densities, const std::vector<double>& canopies,
        const std::vector<std::string>& methods, std::uint64_t seed, bool graph, const std::string& csv);
}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> maps = {"olinda", "luxembourg"}, methods = {"old", "quantile", "morph"};
  std::vector<int> densities = {1, 2, 5, 20};
  std::vector<double> canopies = {0, 2, 5, 10};
  std::uint64_t seed = 1;
  bool no_graph = false;
  std::string csv;
  CLI::App app{"trg_ground_bench: the ground methods against the bundled DEMs (see the top of bench/ground_filter.cpp)"};
  app.add_option("--maps", maps, "bundled DEMs, comma-separated")->delimiter(',')->check(CLI::IsMember({"olinda", "luxembourg"}));
  app.add_option("--densities", densities, "points per cell, comma-separated")->delimiter(',')->check(CLI::Range(1, 100));
  app.add_option("--canopy", canopies, "percent of points above the ground, comma-separated")
      ->delimiter(',')
      ->check(CLI::Range(0.0, 50.0));
  app.add_option("--methods", methods, "old, quantile, morph, pcl")
      ->delimiter(',')
      ->check(CLI::IsMember({"old", "quantile", "morph", "pcl"}));
  app.add_option("--seed", seed, "seed of every cloud");
  app.add_flag("--no-graph", no_graph, "skip the graph builds");
  app.add_option("--csv", csv, "also write the rows to this CSV (atomically)");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(maps, densities, canopies, methods, seed, !no_graph, csv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}

namespace {
int run(const std::vector<std::string>& maps, const std::vector<int>& densities, const std::vector<double>& canopies,
        const std::vector<std::string>& methods, std::uint64_t seed, bool graph, const std::string& csv) {
  // the CSV is written atomically at the end (trg::io::write_file_atomically), its folder checked now
  if (!csv.empty()) io::check_output_path(csv);
  std::ostringstream out;
  if (!csv.empty()) {
    out << "map,points_per_cell,canopy_percent,method,points,median_err_m,p99_err_m,known,nodes,dem_nodes,build,seconds,"
           "s_per_million\n";
  }
  const Params params;
  io::PointCloudOptions base;
  std::printf("filter: max_window %.2f m, slope %.2f, initial_distance %.2f m, max_distance %.2f m; ground_quantile %.2f\n",
              base.morphological.max_window, base.morphological.slope, base.morphological.initial_distance,
              base.morphological.max_distance, base.ground_quantile);
  std::printf("| map | pts/cell | canopy | method | min_points | median err | p99 err | known | nodes (DEM) | s / M pts |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t mi = 0; mi < maps.size(); ++mi) {
    const ElevationMap truth = io::load_raster(std::string(TRG_DATA_DIR) + "/" + maps[mi] + "_50m.tif");
    const Point2 start = find_start(truth, params);
    const int dem_nodes = graph ? GraphBuilder(truth, params).build(start).graph.node_count() : 0;
    std::fprintf(stderr, "%s: start (%.1f, %.1f), DEM graph %d nodes\n", maps[mi].c_str(), start.x, start.y, dem_nodes);
    for (const int d : densities)
      for (const double c : canopies) {
        const Cloud cloud = make_cloud(truth, d, c, start, seed * 1000003u + mi * 10007u + d * 101u + static_cast<unsigned>(c * 10));
        const std::size_t n = cloud.xyz.size() / 3;
        for (const std::string& spec : methods) {
          // "method@q": with ground_quantile q
          const std::string method = spec.substr(0, spec.find('@'));
          io::PointCloudOptions o = base;
          if (spec.find('@') != std::string::npos) o.ground_quantile = std::stod(spec.substr(spec.find('@') + 1));
          o.resolution = truth.resolution();
          o.bounds = Box{truth.x_min(), truth.y_min(), truth.x_max(), truth.y_max()};
          const double* xyz = cloud.xyz.data();
          std::size_t points = n;
          std::vector<double> kept;
          double filter_seconds = 0.0;
          std::string label = method;
          if (method == "old") {
            o.ground_method = io::GroundMethod::Quantile;
            o.min_points = 3;
            label = "quantile, min_points 3";
          } else if (method == "quantile") {
            o.ground_method = io::GroundMethod::Quantile;
            label = "quantile";
          } else if (method == "morph") {
            o.ground_method = io::GroundMethod::Morphological;
            label = "morphological";
          } else if (method == "pcl") {
#ifdef TRG_HAVE_PCL_SEGMENTATION
            pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
            pc->reserve(n);
            for (std::size_t i = 0; i < n; ++i)
              pc->push_back(pcl::PointXYZ(static_cast<float>(xyz[3 * i]), static_cast<float>(xyz[3 * i + 1]),
                                          static_cast<float>(xyz[3 * i + 2])));
            int last = 3;
            while (2 * (last - 1) + 1 <= std::max(3.0, base.morphological.max_window / truth.resolution())) last = 2 * (last - 1) + 1;
            pcl::ApproximateProgressiveMorphologicalFilter<pcl::PointXYZ> f;
            f.setInputCloud(pc);
            f.setCellSize(static_cast<float>(truth.resolution()));
            f.setMaxWindowSize(last);
            f.setSlope(static_cast<float>(base.morphological.slope));
            f.setInitialDistance(static_cast<float>(base.morphological.initial_distance));
            f.setMaxDistance(static_cast<float>(base.morphological.max_distance));
            f.setBase(2.0f);
            f.setExponential(true);
            f.setNumberOfThreads(1);
            pcl::Indices ground;
            const auto t0 = std::chrono::steady_clock::now();
            f.extract(ground);
            filter_seconds = seconds_since(t0);
            kept.reserve(3 * ground.size());
            for (const auto i : ground) kept.insert(kept.end(), {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]});
            xyz = kept.data();
            points = ground.size();
            o.ground_method = io::GroundMethod::Quantile;
            label = "PCL APMF";
#else
            std::fprintf(stderr, "pcl: built without PCL's segmentation\n");
            continue;
#endif
          } else {
            std::fprintf(stderr, "unknown method %s\n", method.c_str());
            return 2;
          }
          if (o.ground_quantile != base.ground_quantile) label += " q " + std::to_string(o.ground_quantile).substr(0, 4);
          io::PointCloudInfo info;
          const auto t0 = std::chrono::steady_clock::now();
          const ElevationMap m = io::elevation_from_points(xyz, points, o, &info);
          const double seconds = seconds_since(t0) + filter_seconds;
          const Score s = score(truth, m, params, start, graph);
          const double per_million = seconds / (static_cast<double>(n) / 1e6);
          std::printf("| %s | %d | %.0f %% | %s | %d | %.1f mm | %.1f mm | %.1f %% | %d (%d)%s | %.2f |\n", maps[mi].c_str(), d,
                      c, label.c_str(), info.min_points, 1e3 * s.median, 1e3 * s.p99, 100 * s.known, s.nodes, dem_nodes,
                      s.build == "ok" || s.build == "-" ? "" : (" " + s.build).c_str(), per_million);
          std::fflush(stdout);
          if (!csv.empty())
            out << maps[mi] << ',' << d << ',' << c << ",\"" << label << "\"," << n << ',' << s.median << ',' << s.p99 << ','
                << s.known << ',' << s.nodes << ',' << dem_nodes << ',' << s.build << ',' << seconds << ',' << per_million
                << '\n';
        }
      }
  }
  if (!csv.empty()) io::write_file_atomically(csv, [&](std::ostream& f) { f << out.str(); });
  return 0;
}
}  // namespace
