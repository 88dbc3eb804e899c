#include "trg/params.hpp"

#include <cmath>
#include <string>

namespace trg {

namespace {
std::string num(double v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}
void require(bool ok, const char* field, const std::string& what, double value) {
  if (!ok) throw ParamError(std::string("parameter ") + field + " = " + num(value) + ": " + what);
}
}  // namespace

void Params::validate() const {
  require(std::isfinite(r_robot) && r_robot > 0.0, "r_robot", "must be a positive length in metres", r_robot);
  require(std::isfinite(r_exp) && r_exp > r_robot, "r_exp", "must be larger than r_robot (" + num(r_robot) + " m)", r_exp);
  require(std::isfinite(h_max) && h_max > 0.0, "h_max", "must be a positive height in metres", h_max);
  require(std::isfinite(gamma) && gamma >= 0.0 && gamma <= 1.0, "gamma", "must lie in [0, 1]", gamma);
  require(std::isfinite(safety_factor) && safety_factor >= 0.0 && safety_factor <= 1e6, "safety_factor",
          "(Gamma) must lie in [0, 1e6]", safety_factor);
  require(samples_per_expansion >= 1 && samples_per_expansion <= 10000, "samples_per_expansion", "must lie in [1, 10000]", samples_per_expansion);
  require(std::isfinite(min_known_fraction) && min_known_fraction > 0.0 && min_known_fraction <= 1.0,
          "min_known_fraction", "must lie in (0, 1]", min_known_fraction);
  require(max_nodes >= 1 && max_nodes <= 1'000'000'000, "max_nodes", "must lie in [1, 1e9]", max_nodes);
  require(std::isfinite(goal_tolerance) && goal_tolerance > 0.0 && goal_tolerance <= 1e6, "goal_tolerance",
          "must be a positive length in metres (at most 1e6)", goal_tolerance);
  require(std::isfinite(subgoal_tolerance) && subgoal_tolerance > 0.0 && subgoal_tolerance <= 1e6, "subgoal_tolerance",
          "must be a positive length in metres (at most 1e6)", subgoal_tolerance);
  require(smoothing_window >= 1 && smoothing_window <= 1001 && smoothing_window % 2 == 1,
          "smoothing_window", "must be an odd number of points in [1, 1001]", smoothing_window);
  // the step sizes the work of every smoothing (points = path length / step): 1e-6 m took 40 s
  // and 2.5 GB for one path; the map's resolution bounds it further (RiskModel)
  require(std::isfinite(smoothing_step) && smoothing_step >= 1e-3 && smoothing_step <= 1e3, "smoothing_step",
          "must lie in [0.001, 1000] m", smoothing_step);
}

}  // namespace trg
