// trg: every parameter of the planner, validated once.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace trg {

/// Why a parameter is out of range; the message names the field.
class ParamError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Parameters of TRG-planner. Names and defaults follow Table I of the paper
/// (the map resolution comes from the map itself). Lengths in metres.
struct Params {
  // --- Table I ---------------------------------------------------------------------------
  /// r_robot: radius of the robot's inscribed circle (node circle, ellipse semi-minor axis,
  /// merge radius) [m].
  double r_robot = 0.3;
  /// r_exp: node expansion radius, the distance at which new nodes are sampled [m].
  double r_exp = 0.6;
  /// h_max: the largest height difference the robot can overcome [m].
  double h_max = 0.16;
  /// gamma: share of the longitudinal risk in an edge weight (eq. 4), in [0, 1].
  double gamma = 0.2;
  /// Gamma: safety factor of the A* cost (eq. 7), >= 0.
  double safety_factor = 3.0;

  // --- construction knobs the paper leaves open --------------------------------------------
  /// Samples drawn uniformly on the r_exp circle around each reference node (Sec. III-B).
  int samples_per_expansion = 12;
  /// Seed of every random choice; the same seed gives the same graph.
  std::uint64_t seed = 42;
  /// A node circle (and an edge ellipse) needs at least this fraction of its cells known;
  /// cells off the map count as unknown. In (0, 1].
  double min_known_fraction = 0.8;
  /// The map's edge: a node circle and an edge ellipse must lie wholly on the map (a DEM's edge is
  /// not known ground; off-map is not "unknown but mapped"). false: off-map cells count as
  /// unknown cells, which min_known_fraction governs (the behaviour before December 2026).
  bool footprint_on_map = true;
  /// Also refuse an edge when two neighbouring known cells in its ellipse differ by h_max or
  /// more (a step the robot cannot overcome). The paper's condition (ii) compares heights with
  /// the PCA plane, which a step tilts, so alone it lets steps of up to about 2 h_max through;
  /// set false for the paper's conditions exactly.
  bool step_check = true;
  /// Upper bound on the number of nodes a build may add (guards memory on huge maps).
  int max_nodes = 5'000'000;

  // --- navigation with partial knowledge (graph management) --------------------------------
  /// The goal counts as reached within this distance [m].
  double goal_tolerance = 0.5;
  /// A sub-goal counts as reached within this distance [m].
  double subgoal_tolerance = 0.5;

  // --- path post-processing ----------------------------------------------------------------
  /// Window (number of points, odd) of the moving-average smoothing applied to planned paths;
  /// 1 disables smoothing.
  int smoothing_window = 5;
  /// Spacing [m] at which a path is resampled before smoothing.
  double smoothing_step = 0.15;

  /// Throws ParamError naming the first field that is out of range.
  void validate() const;
};

/// Calls f(name, field) for every field of `p`, with the field names the YAML files use: the
/// one list that loaders and writers share. Works on const and non-const Params.
template <class P, class F>
void for_each_param(P& p, F&& f) {
  f("r_robot", p.r_robot);
  f("r_exp", p.r_exp);
  f("h_max", p.h_max);
  f("gamma", p.gamma);
  f("safety_factor", p.safety_factor);
  f("samples_per_expansion", p.samples_per_expansion);
  f("seed", p.seed);
  f("min_known_fraction", p.min_known_fraction);
  f("footprint_on_map", p.footprint_on_map);
  f("step_check", p.step_check);
  f("max_nodes", p.max_nodes);
  f("goal_tolerance", p.goal_tolerance);
  f("subgoal_tolerance", p.subgoal_tolerance);
  f("smoothing_window", p.smoothing_window);
  f("smoothing_step", p.smoothing_step);
}

}  // namespace trg
