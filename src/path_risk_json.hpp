// trg: a plan's per-segment risk and per-point stability margin (issue 16) as JSON, the same
// fields in every output that carries them (the CLI's JSON/GeoJSON, trg serve's answers, the ROS
// node's path_metrics).
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>

#include "trg/risk.hpp"

namespace trg {

/// Per segment: R_lon, R_lat, w, the ground's slope [deg], the avoid share and the zone it crosses.
inline nlohmann::json segments_json(const PathRisk& risk) {
  nlohmann::json a = nlohmann::json::array();
  for (const SegmentRisk& s : risk.segments)
    a.push_back({{"r_lon", s.r_lon}, {"r_lat", s.r_lat}, {"w", s.w}, {"slope_deg", s.slope_deg}, {"avoid", s.avoid},
                 {"zone", to_string(s.zone)}});
  return a;
}

/// Per point: the stability margin h_max - max |h - median| [m] (null where nothing is known).
inline nlohmann::json margins_json(const PathRisk& risk) {
  nlohmann::json a = nlohmann::json::array();
  for (const double m : risk.node_margin) a.push_back(std::isfinite(m) ? nlohmann::json(m) : nlohmann::json(nullptr));
  return a;
}

}  // namespace trg
