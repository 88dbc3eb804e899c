// Path and graph exports (CSV, JSON, GeoJSON).
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "trg/io.hpp"

namespace trg::io {

using nlohmann::json;

namespace {
std::ofstream open_out(const std::string& file) {
  std::ofstream out(file, std::ios::binary);
  if (!out) throw IoError("cannot write '" + file + "'");
  return out;
}

void close_out(std::ofstream& out, const std::string& file) {
  out.flush();
  if (!out) throw IoError("writing '" + file + "' failed");
}

json metrics_json(const PlanResult& plan, double safety_factor) {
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

json points_json(const std::vector<Point3>& pts) {
  json a = json::array();
  for (const Point3& p : pts) a.push_back({p.x, p.y, p.z});
  return a;
}
}  // namespace

void write_path_csv(const std::string& file, const Path& path) {
  std::ofstream out = open_out(file);
  out << "x,y,z,s,w\n";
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
    std::snprintf(line, sizeof line, "%.4f,%.4f,%.4f,%.4f,%.5f\n", p.x, p.y, p.z, s, w);
    out << line;
  }
  close_out(out, file);
}

void write_plan_json(const std::string& file, const PlanResult& plan, double safety_factor) {
  json j = metrics_json(plan, safety_factor);
  j["message"] = plan.message;
  j["path"] = points_json(plan.path.points);
  j["segment_w"] = plan.path.segment_w;
  j["node_ids"] = plan.path.node_ids;
  j["smoothed"] = points_json(plan.smoothed);
  std::ofstream out = open_out(file);
  out << j.dump(1) << '\n';
  close_out(out, file);
}

void write_plan_geojson(const std::string& file, const PlanResult& plan, double safety_factor) {
  const auto line = [](const std::vector<Point3>& pts) {
    return json{{"type", "LineString"}, {"coordinates", points_json(pts)}};
  };
  json props = metrics_json(plan, safety_factor);
  json raw_props = props, smooth_props = props;
  raw_props["kind"] = "raw";
  smooth_props["kind"] = "smoothed";
  json fc = {{"type", "FeatureCollection"},
             {"features",
              {{{"type", "Feature"}, {"properties", raw_props}, {"geometry", line(plan.path.points)}},
               {{"type", "Feature"}, {"properties", smooth_props}, {"geometry", line(plan.smoothed)}}}}};
  std::ofstream out = open_out(file);
  out << fc.dump(1) << '\n';
  close_out(out, file);
}

void write_plan(const std::string& file, const PlanResult& plan, double safety_factor) {
  const auto ends_with = [&](const std::string& suffix) {
    return file.size() >= suffix.size() && file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  if (ends_with(".csv")) write_path_csv(file, plan.path);
  else if (ends_with(".geojson")) write_plan_geojson(file, plan, safety_factor);
  else if (ends_with(".json")) write_plan_json(file, plan, safety_factor);
  else throw IoError("'" + file + "': unknown output format (use .csv, .json or .geojson)");
}

void write_graph_json(const std::string& file, const Graph& graph) {
  json nodes = json::array(), edges = json::array();
  for (const Node& n : graph.nodes()) nodes.push_back({n.p.x, n.p.y, n.p.z, to_string(n.state)});
  for (const Edge& e : graph.edges())
    if (e.alive) edges.push_back({e.a, e.b, e.d, e.w});
  json j = {{"nodes", nodes}, {"edges", edges},
            {"node_fields", {"x", "y", "z", "state"}}, {"edge_fields", {"i", "j", "d", "w"}}};
  std::ofstream out = open_out(file);
  out << j.dump() << '\n';
  close_out(out, file);
}

}  // namespace trg::io
