// Path and graph exports (CSV, JSON, GeoJSON).
#include <cmath>
#include <cstdio>
#include <optional>
#include <nlohmann/json.hpp>

#include "trg/atomic_file.hpp"
#include "trg/io.hpp"
#include "json_text.hpp"
#include "path_risk_json.hpp"

namespace trg::io {

using nlohmann::json;

namespace {
json metrics_json(const PlanResult& plan, double safety_factor) {
  if (!plan.found())  // no path: the status and why, no metrics of a path that is not there
    return {{"status", to_string(plan.status)}, {"message", plan.message}, {"safety_factor", safety_factor}};
  return {{"status", to_string(plan.status)},
          {"safety_factor", safety_factor},
          {"length_m", plan.metrics.length},
          {"risk_sum", plan.metrics.risk_sum},
          {"normalised_risk", plan.metrics.normalised_risk},
          {"direct_distance_m", plan.metrics.direct_distance},
          {"waypoints", plan.metrics.nodes},
          {"cost", plan.cost},
          {"expanded", plan.expanded},
          {"smoothed_length_m", polyline_length(plan.smoothed)}};
}



/// Puts points into the output frame: lon/lat when asked for (or when `force_lonlat`), else the
/// map's own coordinates.
class FrameMapper {
 public:
  FrameMapper(const OutputFrame& frame, bool force_lonlat = false) {
    if (frame.lonlat || (force_lonlat && !frame.crs.empty())) transform_.emplace(frame.crs);
  }
  bool lonlat() const { return transform_.has_value(); }
  Point3 operator()(const Point3& p) const {
    if (!transform_) return p;
    const Point2 ll = transform_->to_lonlat({p.x, p.y});
    return {ll.x, ll.y, p.z};
  }

 private:
  std::optional<LonLatTransform> transform_;
};

json points_json(const std::vector<Point3>& pts, const FrameMapper& to_frame) {
  json a = json::array();
  for (const Point3& q : pts) {
    const Point3 p = to_frame(q);
    a.push_back({p.x, p.y, p.z});
  }
  return a;
}

json frame_json(const OutputFrame& frame, const FrameMapper& mapper) {
  if (mapper.lonlat()) return {{"name", "WGS 84 longitude/latitude"}, {"epsg", 4326}, {"axes", "lon, lat, z [deg, deg, m]"}};
  if (frame.crs.empty()) return {{"name", "map frame"}, {"epsg", nullptr}, {"axes", "x, y, z [m]"}};
  return {{"name", frame.crs.name}, {"epsg", frame.crs.epsg ? json(frame.crs.epsg) : json(nullptr)}, {"axes", "x, y, z [m]"}};
}

/// A GeoJSON writer's coordinates: lon/lat (RFC 7946) when asked for or when the CRS cannot be
/// named by an EPSG code; else the map's CRS, named in the (2008 GeoJSON) "crs" member.
FrameMapper geojson_mapper(const OutputFrame& frame) { return FrameMapper(frame, !frame.crs.empty() && frame.crs.epsg == 0); }

void add_geojson_crs(json& fc, const OutputFrame& frame, const FrameMapper& mapper) {
  if (!mapper.lonlat() && frame.crs.epsg != 0)
    fc["crs"] = {{"type", "name"}, {"properties", {{"name", "urn:ogc:def:crs:EPSG::" + std::to_string(frame.crs.epsg)}}}};
}
}  // namespace

void write_path_csv(const std::string& file, const Path& path, const OutputFrame& frame, const PathRisk* risk) {
  const FrameMapper to_frame(frame);
  AtomicFile f(file);
  std::ostream& out = f.stream();
  // the per-segment risk when it fits the path (columns of the segment that ends at the point)
  const bool with_risk = risk && !path.points.empty() && risk->node_margin.size() == path.points.size() &&
                         risk->segments.size() + 1 == path.points.size();
  out << (to_frame.lonlat() ? "lon,lat,z,s,w" : "x,y,z,s,w") << (with_risk ? ",r_lon,r_lat,slope_deg,zone,margin\n" : "\n");
  char line[160];
  double s = 0.0;
  for (std::size_t k = 0; k < path.points.size(); ++k) {
    const Point3& p = path.points[k];
    double w = 0.0;
    if (k > 0) {
      const Point3& q = path.points[k - 1];
      s += std::sqrt((p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y) + (p.z - q.z) * (p.z - q.z));
      w = path.segment_w[k - 1];
    }
    if (to_frame.lonlat()) {
      const Point3 ll = to_frame(p);
      std::snprintf(line, sizeof line, "%.9f,%.9f,%.4f,%.4f,%.5f", ll.x, ll.y, p.z, s, w);
    } else {
      std::snprintf(line, sizeof line, "%.4f,%.4f,%.4f,%.4f,%.5f", p.x, p.y, p.z, s, w);
    }
    out << line;
    if (with_risk) {
      const SegmentRisk seg = k > 0 ? risk->segments[k - 1] : SegmentRisk{};
      const double m = risk->node_margin[k];
      char margin[32] = "";
      if (std::isfinite(m)) std::snprintf(margin, sizeof margin, "%.4f", m);  // empty: nothing known there
      std::snprintf(line, sizeof line, ",%.5f,%.5f,%.3f,%s,%s", seg.r_lon, seg.r_lat, seg.slope_deg, to_string(seg.zone), margin);
      out << line;
    }
    out << '\n';
  }
  f.commit();
}

void write_plan_json(const std::string& file, const PlanResult& plan, double safety_factor, const OutputFrame& frame) {
  const FrameMapper to_frame(frame);
  json j = metrics_json(plan, safety_factor);
  j["message"] = plan.message;
  j["crs"] = frame_json(frame, to_frame);
  // no path: the same keys, empty (whatever a failed plan carries is not a path)
  const bool found = plan.found();
  j["path"] = found ? points_json(plan.path.points, to_frame) : json::array();
  j["segment_w"] = found ? json(plan.path.segment_w) : json::array();
  j["node_ids"] = found ? json(plan.path.node_ids) : json::array();
  j["smoothed"] = found ? points_json(plan.smoothed, to_frame) : json::array();
  j["segments"] = found ? segments_json(plan.risk) : json::array();
  j["node_margin"] = found ? margins_json(plan.risk) : json::array();
  write_file_atomically(file, [&](std::ostream& out) { out << trg::json_text(j, 1) << '\n'; });
}

void write_plan_geojson(const std::string& file, const PlanResult& plan, double safety_factor, const OutputFrame& frame) {
  const FrameMapper to_frame = geojson_mapper(frame);
  const auto line = [&](const std::vector<Point3>& pts) {
    return json{{"type", "LineString"}, {"coordinates", points_json(pts, to_frame)}};
  };
  json props = metrics_json(plan, safety_factor);
  json fc = {{"type", "FeatureCollection"}, {"features", json::array()}};
  if (plan.found()) {
    json raw_props = props, smooth_props = props;
    raw_props["kind"] = "raw";
    smooth_props["kind"] = "smoothed";
    raw_props["node_margin"] = margins_json(plan.risk);
    fc["features"] = {{{"type", "Feature"}, {"properties", raw_props}, {"geometry", line(plan.path.points)}},
                      {{"type", "Feature"}, {"properties", smooth_props}, {"geometry", line(plan.smoothed)}}};
    // one LineString per segment of the raw path with its risk (for a GIS to colour by)
    const json segs = segments_json(plan.risk);
    if (segs.size() + 1 == plan.path.points.size())
      for (std::size_t k = 0; k < segs.size(); ++k) {
        json sp = segs[k];
        sp["kind"] = "segment";
        sp["index"] = k;
        fc["features"].push_back({{"type", "Feature"}, {"properties", sp},
                                  {"geometry", line({plan.path.points[k], plan.path.points[k + 1]})}});
      }
  } else {
    fc["properties"] = props;  // no features; the status and reason as a foreign member (RFC 7946, 6.1)
  }
  add_geojson_crs(fc, frame, to_frame);
  write_file_atomically(file, [&](std::ostream& out) { out << trg::json_text(fc, 1) << '\n'; });
}

void write_plan(const std::string& file, const PlanResult& plan, double safety_factor, const OutputFrame& frame) {
  const auto ends_with = [&](const std::string& suffix) {
    return file.size() >= suffix.size() && file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends_with(".csv")) write_path_csv(file, plan.found() ? plan.path : Path{}, frame, plan.found() ? &plan.risk : nullptr);  // no path: the header only
  else if (ends_with(".geojson")) write_plan_geojson(file, plan, safety_factor, frame);
  else if (ends_with(".json")) write_plan_json(file, plan, safety_factor, frame);
  else throw IoError("'" + file + "': unknown output format (use .csv, .json or .geojson)");
}

void write_graph_json(const std::string& file, const Graph& graph) {
  json nodes = json::array(), edges = json::array();
  for (const Node& n : graph.nodes()) nodes.push_back({n.p.x, n.p.y, n.p.z, to_string(n.state)});
  for (const Edge& e : graph.edges())
    if (e.alive) edges.push_back({e.a, e.b, e.d, e.w});
  json j = {{"nodes", nodes}, {"edges", edges},
            {"node_fields", {"x", "y", "z", "state"}}, {"edge_fields", {"i", "j", "d", "w"}}};
  write_file_atomically(file, [&](std::ostream& out) { out << trg::json_text(j) << '\n'; });
}

void write_graph_geojson(const std::string& file, const Graph& graph, double safety_factor, const OutputFrame& frame,
                         const std::string& frame_id) {
  // Streamed (a graph can have millions of edges): one feature per line, coordinates to 0.1 mm
  // in metres or 1e-9 degrees in lon/lat.
  const FrameMapper to_frame = geojson_mapper(frame);
  const char* xy_fmt = to_frame.lonlat() ? "%.9f,%.9f" : "%.4f,%.4f";
  AtomicFile f(file);
  std::ostream& out = f.stream();
  json head = {{"type", "FeatureCollection"}, {"name", "trg_graph"}};
  add_geojson_crs(head, frame, to_frame);
  std::string h = trg::json_text(head);
  h.pop_back();  // reopen the object to append the features
  out << h << ",\"features\":[\n";
  const std::string frame_str = trg::json_text(json(frame_id));
  char xy[2][96];
  char buf[512];
  bool first = true;
  const auto sep = [&] {
    if (!first) out << ",\n";
    first = false;
  };
  std::vector<Point3> pos(graph.node_count());
  for (int i = 0; i < graph.node_count(); ++i) pos[i] = to_frame(graph.node(i).p);
  for (int i = 0; i < graph.node_count(); ++i) {
    const Node& n = graph.node(i);
    if (n.state == NodeState::Invalid) continue;
    std::snprintf(xy[0], sizeof xy[0], xy_fmt, pos[i].x, pos[i].y);
    std::snprintf(buf, sizeof buf,
                  "{\"type\":\"Feature\",\"properties\":{\"id\":%d,\"frame\":%s,\"metadata\":{\"z\":%.4f,\"state\":\"%s\"}},"
                  "\"geometry\":{\"type\":\"Point\",\"coordinates\":[%s]}}",
                  i, frame_str.c_str(), n.p.z, to_string(n.state), xy[0]);
    sep();
    out << buf;
  }
  const long long first_edge_id = graph.node_count();
  for (int e = 0; e < graph.edge_count(); ++e) {
    const Edge& ed = graph.edge(e);
    if (!ed.alive || graph.node(ed.a).state == NodeState::Invalid || graph.node(ed.b).state == NodeState::Invalid) continue;
    const double cost = ed.d * (1.0 + safety_factor * ed.w) * (1.0 + ed.avoid);  // eq. 7, avoid zones included
    for (int dir = 0; dir < 2; ++dir) {
      const int from = dir == 0 ? ed.a : ed.b, to = dir == 0 ? ed.b : ed.a;
      std::snprintf(xy[0], sizeof xy[0], xy_fmt, pos[from].x, pos[from].y);
      std::snprintf(xy[1], sizeof xy[1], xy_fmt, pos[to].x, pos[to].y);
      std::snprintf(buf, sizeof buf,
                    "{\"type\":\"Feature\",\"properties\":{\"id\":%lld,\"startid\":%d,\"endid\":%d,\"cost\":%.10g,"
                    "\"overridable\":false,\"d\":%.10g,\"w\":%.10g,\"avoid\":%.6g},"
                    "\"geometry\":{\"type\":\"LineString\",\"coordinates\":[[%s],[%s]]}}",
                    first_edge_id + 2LL * e + dir, from, to, cost, ed.d, ed.w, static_cast<double>(ed.avoid), xy[0], xy[1]);
      sep();
      out << buf;
    }
  }
  out << "\n]}\n";
  f.commit();
}

}  // namespace trg::io
