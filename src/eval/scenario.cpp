// Scenarios of the paper's experiments (Sec. IV-A): Short, Medium, Long.
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include "eval/eval.hpp"

namespace trg::eval {

namespace {
// 53 random bits -> [0, 1), the same on every standard library
double unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

std::vector<Scenario> make_scenarios(const ElevationMap& map, const Params& params, const std::string& sequence,
                                     double distance, int count, std::uint64_t seed) {
  const RiskModel risk(map, params);
  std::mt19937_64 rng(seed);
  const double two_pi = 2.0 * std::numbers::pi;
  std::vector<Scenario> out;
  const double margin = std::hypot(0.5 * params.r_exp, params.r_robot);  // footprint half-diagonal
  const long max_tries = 2000L * count + 100000L;
  for (long tries = 0; static_cast<int>(out.size()) < count; ++tries) {
    if (tries > max_tries)
      throw std::runtime_error("scenarios: found only " + std::to_string(out.size()) + " of " + std::to_string(count) +
                               " standable start/goal pairs " + std::to_string(distance) + " m apart on this map");
    Scenario sc;
    sc.sequence = sequence;
    sc.distance = distance;
    sc.start = {map.x_min() + unit(rng) * (map.x_max() - map.x_min()), map.y_min() + unit(rng) * (map.y_max() - map.y_min())};
    const double dir = two_pi * unit(rng);
    sc.goal = {sc.start.x + distance * std::cos(dir), sc.start.y + distance * std::sin(dir)};
    sc.start_heading = two_pi * unit(rng);
    sc.goal_heading = two_pi * unit(rng);
    // resampled whenever a position is not suitable for the robot to stand: eq. 1, and the whole
    // footprint (r_exp long, 2 r_robot wide, any heading) on the map
    const auto inside = [&](Point2 p) {
      return p.x - margin >= map.x_min() && p.x + margin <= map.x_max() && p.y - margin >= map.y_min() &&
             p.y + margin <= map.y_max();
    };
    if (!inside(sc.start) || !inside(sc.goal) || !risk.evaluate_node(sc.start).stable || !risk.evaluate_node(sc.goal).stable)
      continue;
    out.push_back(sc);
  }
  return out;
}

std::vector<Scenario> paper_scenarios(const ElevationMap& map, const Params& params, int count, std::uint64_t seed) {
  std::vector<Scenario> all;
  const struct {
    const char* name;
    double distance;
  } seqs[] = {{"Short", 10.0}, {"Medium", 20.0}, {"Long", 30.0}};
  for (int k = 0; k < 3; ++k) {
    std::vector<Scenario> s = make_scenarios(map, params, seqs[k].name, seqs[k].distance, count, seed + 1000003ULL * k);
    for (Scenario& sc : s) {
      sc.id = static_cast<int>(all.size());
      all.push_back(sc);
    }
  }
  return all;
}

}  // namespace trg::eval
