// PRM* (OMPL) behind the Method interface: the sampling-based baseline of the paper's Sec. IV.
// State validity = the robot can stand there (eq. 1); motion validity = the TRG edge conditions
// (eq. 3, i-iii). The roadmap is grown once in init() with exactly `samples` milestones and
// reused by every query.
//
// OMPL notes (1.5.2, what this file relies on):
// - ompl::RNG::setSeed() only takes effect before the first RNG of the process exists; later
//   calls are ignored (OMPL logs an error). We set it once per process, from the seed of the
//   first PRM* made, and do not rely on it for determinism: the sampler that places the
//   milestones has its own RNG seeded from `seed` (RNG::setLocalSeed), so two planners with the
//   same seed build the same roadmap in one process, whatever ran before. The remaining RNGs
//   (pivot choice inside the GNAT nearest-neighbour tree) take process-wide seeds, but GNAT's
//   k-nearest search is exact, so they change no result.
// - PRM::solve() runs the roadmap construction on the calling thread and the solution check on
//   a second thread, growing the roadmap until a solution is found or the termination condition
//   fires: a timed condition would make the roadmap (and the path) depend on timing and grow it
//   past `samples`. Our termination condition therefore reads "stop" on the calling thread (no
//   growth) and lets the checker thread run exactly one check (start and goal in the same
//   component -> A* on the roadmap); an infinite cost threshold makes the first path found
//   count as exact. The query is deterministic and the roadmap does not grow while solving.
// - clearQuery() forgets the start and goal but leaves their milestones in the roadmap (OMPL
//   has no public way to remove them), so after n queries the roadmap holds samples + 2n
//   milestones; results depend on the query sequence, deterministically.
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "eval/eval.hpp"

#if defined(TRG_HAVE_OMPL) && TRG_HAVE_OMPL

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

namespace trg::eval {

namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

/// 32-bit OMPL seed from a 64-bit one (splitmix64 finaliser; never 0).
std::uint_fast32_t ompl_seed(std::uint64_t seed) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  const auto s = static_cast<std::uint_fast32_t>(z & 0xffffffffULL);
  return s == 0 ? 1 : s;
}

Point2 xy_of(const ob::State* s) {
  const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  return {v->values[0], v->values[1]};
}

/// Uniform sampler of the plane with its own seeded RNG (see the notes above).
class SeededSampler final : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint_fast32_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

/// eq. 1: the robot can stand at the state. Counts its calls (the sampling effort).
class StandableChecker final : public ob::StateValidityChecker {
 public:
  StandableChecker(const ob::SpaceInformationPtr& si, const ElevationMap& map, const Params& params)
      : ob::StateValidityChecker(si), risk_(map, params) {}
  bool isValid(const ob::State* s) const override {
    ++checks_;
    return risk_.evaluate_node(xy_of(s)).stable;
  }
  std::uint64_t checks() const { return checks_; }

 private:
  RiskModel risk_;
  mutable std::uint64_t checks_ = 0;
};

/// The TRG edge conditions: both ends standable and the straight motion feasible (eq. 3).
class EdgeValidator final : public ob::MotionValidator {
 public:
  EdgeValidator(const ob::SpaceInformationPtr& si, const ElevationMap& map, const Params& params)
      : ob::MotionValidator(si), risk_(map, params) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = feasible(s1, s2);
    if (ok) ++valid_;
    else ++invalid_;
    return ok;
  }
  /// The edge is checked as a whole (like the TRG): on failure the last valid state is s1.
  bool checkMotion(const ob::State* s1, const ob::State* s2, std::pair<ob::State*, double>& last_valid) const override {
    if (checkMotion(s1, s2)) return true;
    if (last_valid.first != nullptr) si_->copyState(last_valid.first, s1);
    last_valid.second = 0.0;
    return false;
  }

 private:
  bool feasible(const ob::State* s1, const ob::State* s2) const {
    const Point2 a = xy_of(s1), b = xy_of(s2);
    const NodeEval na = risk_.evaluate_node(a);
    if (!na.stable) return false;
    const NodeEval nb = risk_.evaluate_node(b);
    if (!nb.stable) return false;
    return risk_.evaluate_edge({a.x, a.y, na.z}, {b.x, b.y, nb.z}).feasible();
  }
  RiskModel risk_;
};

class PrmStar final : public Method {
 public:
  PrmStar(const Params& params, int samples, std::uint64_t seed) : params_(params), samples_(samples), seed_(seed) {
    params_.validate();
    if (samples <= 0) throw std::invalid_argument("PRM*: samples must be positive, got " + std::to_string(samples));
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
    // Once per process, before this planner creates anything random (ignored by OMPL if some
    // RNG already exists; determinism does not depend on it, see the notes above).
    static std::once_flag once;
    std::call_once(once, [&] { ompl::RNG::setSeed(ompl_seed(seed)); });
  }

  std::string name() const override { return "PRM*"; }

  double init(const ElevationMap& map, Point2) override {
    const auto t0 = Clock::now();
    planner_.reset();
    pdef_.reset();
    si_.reset();
    map_ = &map;
    risk_.emplace(map, params_);

    auto space = std::make_shared<ob::RealVectorStateSpace>(2);
    ob::RealVectorBounds bounds(2);
    bounds.setLow(0, map.x_min());
    bounds.setHigh(0, map.x_max());
    bounds.setLow(1, map.y_min());
    bounds.setHigh(1, map.y_max());
    space->setBounds(bounds);
    const std::uint_fast32_t local_seed = ompl_seed(seed_);
    space->setStateSamplerAllocator(
        [local_seed](const ob::StateSpace* s) { return std::make_shared<SeededSampler>(s, local_seed); });

    si_ = std::make_shared<ob::SpaceInformation>(space);
    auto checker = std::make_shared<StandableChecker>(si_, map, params_);
    si_->setStateValidityChecker(checker);
    si_->setMotionValidator(std::make_shared<EdgeValidator>(si_, map, params_));
    si_->setup();

    pdef_ = std::make_shared<ob::ProblemDefinition>(si_);
    auto objective = std::make_shared<ob::PathLengthOptimizationObjective>(si_);
    // any path counts as satisfying: the query stops at the first (A*-shortest) roadmap path
    objective->setCostThreshold(ob::Cost(std::numeric_limits<double>::infinity()));
    pdef_->setOptimizationObjective(objective);

    planner_ = std::make_shared<og::PRMstar>(si_);
    planner_->setProblemDefinition(pdef_);
    planner_->setup();
    // growRoadmap() adds one milestone per loop and checks the condition after each, so the
    // count is exact. The check budget stops it on terrain with (almost) nowhere to stand.
    const auto target = static_cast<unsigned long>(samples_);
    const std::uint64_t budget = std::max<std::uint64_t>(1000000, 1000ULL * static_cast<std::uint64_t>(samples_));
    planner_->growRoadmap(ob::PlannerTerminationCondition(
        [&] { return planner_->milestoneCount() >= target || checker->checks() >= budget; }));
    roadmap_size_ = planner_->milestoneCount();
    return ms_since(t0);
  }

  MethodResult plan(Point2 start, Point2 goal) override {
    MethodResult out;
    const auto t0 = Clock::now();
    if (!planner_) {
      out.note = "PRM*: init() was not called";
      return out;
    }
    const auto fail = [&](std::string why) {
      out.note = std::move(why);
      out.plan_ms = ms_since(t0);
      return out;
    };
    if (!map_->contains(start)) return fail("start is off the map");
    if (!map_->contains(goal)) return fail("goal is off the map");
    if (!risk_->evaluate_node(start).stable) return fail("start is not standable (eq. 1)");
    if (!risk_->evaluate_node(goal).stable) return fail("goal is not standable (eq. 1)");

    ob::ScopedState<ob::RealVectorStateSpace> s(si_), g(si_);
    s[0] = start.x;
    s[1] = start.y;
    g[0] = goal.x;
    g[1] = goal.y;
    pdef_->clearSolutionPaths();
    pdef_->setStartAndGoalStates(s, g);
    planner_->clearQuery();  // keep the roadmap, forget the previous query

    // "Stop" on this thread: the roadmap does not grow. One check on OMPL's solution thread.
    const auto caller = std::this_thread::get_id();
    std::atomic<int> checks{0};
    const ob::PlannerTerminationCondition ptc([&] {
      if (std::this_thread::get_id() == caller) return true;
      return checks.fetch_add(1) >= 1;
    });
    const ob::PlannerStatus status = planner_->solve(ptc);
    if (status != ob::PlannerStatus::EXACT_SOLUTION || !pdef_->hasExactSolution())
      return fail("start and goal are not connected on the PRM* roadmap (" + std::to_string(roadmap_size_) +
                  " milestones): " + status.asString());

    const auto* path = pdef_->getSolutionPath()->as<og::PathGeometric>();
    out.path.reserve(path->getStateCount());
    for (std::size_t k = 0; k < path->getStateCount(); ++k) {
      const Point2 p = xy_of(path->getState(k));
      double z = risk_->evaluate_node(p).z;
      if (std::isnan(z)) z = map_->height_at(p);
      out.path.push_back({p.x, p.y, z});
    }
    out.found = true;
    out.plan_ms = ms_since(t0);
    return out;
  }

 private:
  Params params_;
  int samples_;
  std::uint64_t seed_;
  const ElevationMap* map_ = nullptr;
  std::optional<RiskModel> risk_;
  ob::SpaceInformationPtr si_;
  ob::ProblemDefinitionPtr pdef_;
  std::shared_ptr<og::PRMstar> planner_;
  unsigned long roadmap_size_ = 0;
};

}  // namespace

std::unique_ptr<Method> make_prm_star(const Params& params, int samples, std::uint64_t seed) {
  return std::make_unique<PrmStar>(params, samples, seed);
}

}  // namespace trg::eval

#else  // no OMPL in this build

namespace trg::eval {

std::unique_ptr<Method> make_prm_star(const Params&, int, std::uint64_t) { return nullptr; }

}  // namespace trg::eval

#endif
