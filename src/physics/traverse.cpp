// The physics traversal evaluator: spawn, pure pursuit, MuJoCo steps, outcomes and metrics.
#include "physics/traverse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace trg::physics {

namespace {
constexpr double kPi = 3.14159265358979323846;

double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

std::string fmt1(const char* f, double v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// z-y-x Euler angles and tilt of a rotation matrix (row-major, body axes in the columns).
struct Attitude {
  double roll, pitch, yaw, tilt;
};
Attitude attitude(const mjtNum* R) {
  Attitude a;
  a.yaw = std::atan2(R[3], R[0]);
  a.pitch = std::asin(std::clamp(-R[6], -1.0, 1.0));
  a.roll = std::atan2(R[7], R[8]);
  a.tilt = std::acos(std::clamp(R[8], -1.0, 1.0));
  return a;
}
}  // namespace

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::Reached: return "reached";
    case Outcome::Fell: return "fell";
    case Outcome::Stuck: return "stuck";
    case Outcome::LeftMap: return "left map";
    case Outcome::Timeout: return "timeout";
    case Outcome::Unstable: return "unstable";
  }
  return "?";
}

double draw_friction(std::uint64_t seed, double lo, double hi) {
  const double u = static_cast<double>(splitmix64(seed) >> 11) * 0x1.0p-53;
  return lo + u * (hi - lo);
}

// ---- pure pursuit ---------------------------------------------------------------------------

PathFollower::PathFollower(const std::vector<Point3>& path, double lookahead) : lookahead_(lookahead) {
  if (!(lookahead > 0) || !std::isfinite(lookahead)) throw std::invalid_argument("path follower: lookahead must be > 0");
  for (const Point3& p : path) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw std::invalid_argument("path: a point has a non-finite coordinate");
    if (!pts_.empty() && std::hypot(p.x - pts_.back().x, p.y - pts_.back().y) < 1e-6) continue;
    pts_.push_back(p);
  }
  if (pts_.size() < 2) throw std::invalid_argument("path: it needs at least two distinct points");
  s_.assign(pts_.size(), 0.0);
  l3_.assign(pts_.size(), 0.0);
  for (std::size_t k = 1; k < pts_.size(); ++k) {
    const double dx = pts_[k].x - pts_[k - 1].x, dy = pts_[k].y - pts_[k - 1].y, dz = pts_[k].z - pts_[k - 1].z;
    s_[k] = s_[k - 1] + std::hypot(dx, dy);
    l3_[k] = l3_[k - 1] + std::sqrt(dx * dx + dy * dy + dz * dz);
  }
}

double PathFollower::length3d(double s) const {
  if (s <= 0) return 0.0;
  if (s >= s_.back()) return l3_.back();
  const std::size_t k = static_cast<std::size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin()) - 1;
  return l3_[k] + (s - s_[k]) / (s_[k + 1] - s_[k]) * (l3_[k + 1] - l3_[k]);
}

Point2 PathFollower::at(double s) const {
  if (s <= 0) return {pts_.front().x, pts_.front().y};
  if (s >= s_.back()) return {pts_.back().x, pts_.back().y};
  const std::size_t k = static_cast<std::size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin()) - 1;
  const double u = (s - s_[k]) / (s_[k + 1] - s_[k]);
  return {pts_[k].x + u * (pts_[k + 1].x - pts_[k].x), pts_[k].y + u * (pts_[k + 1].y - pts_[k].y)};
}

double PathFollower::initial_heading() const {
  const Point2 t = at(std::min(lookahead_, s_.back()));
  return std::atan2(t.y - pts_.front().y, t.x - pts_.front().x);
}

PathFollower::Step PathFollower::update(Point2 pos, double yaw, double speed, double max_yaw_rate) {
  // closest point, forward from the last one
  const double window = s_closest_ + lookahead_ + 2.0;
  double best = std::numeric_limits<double>::infinity(), best_s = s_closest_;
  std::size_t best_seg = seg_;
  for (std::size_t k = seg_; k + 1 < pts_.size() && s_[k] <= window; ++k) {
    const double ax = pts_[k].x, ay = pts_[k].y, dx = pts_[k + 1].x - ax, dy = pts_[k + 1].y - ay;
    const double len2 = dx * dx + dy * dy;
    double u = ((pos.x - ax) * dx + (pos.y - ay) * dy) / len2;
    u = std::clamp(u, 0.0, 1.0);
    const double sk = s_[k] + u * (s_[k + 1] - s_[k]);
    if (sk < s_closest_) continue;  // never backwards
    const double d = std::hypot(pos.x - (ax + u * dx), pos.y - (ay + u * dy));
    if (d < best) {
      best = d;
      best_s = sk;
      best_seg = k;
    }
  }
  if (!std::isfinite(best)) {  // only points behind: stay where we were
    const Point2 c = at(s_closest_);
    best = std::hypot(pos.x - c.x, pos.y - c.y);
  }
  s_closest_ = best_s;
  seg_ = best_seg;
  Step st;
  st.s = s_closest_;
  st.cross_track = best;
  st.goal_distance = std::hypot(pos.x - pts_.back().x, pos.y - pts_.back().y);
  st.target = at(s_closest_ + lookahead_);
  const double tx = st.target.x - pos.x, ty = st.target.y - pos.y;
  const double d = std::hypot(tx, ty);
  const double alpha = d > 1e-6 ? wrap(std::atan2(ty, tx) - yaw) : 0.0;
  if (std::abs(alpha) > kPi / 3) {
    st.cmd.v_forward = 0;
    st.cmd.yaw_rate = alpha > 0 ? max_yaw_rate : -max_yaw_rate;
    return st;
  }
  double v = speed * std::cos(alpha);
  if (st.goal_distance < lookahead_) v *= std::max(0.4, st.goal_distance / lookahead_);
  const double curvature = 2.0 * std::sin(alpha) / std::max(d, 0.05);
  st.cmd.v_forward = v;
  st.cmd.yaw_rate = std::clamp(v * curvature, -max_yaw_rate, max_yaw_rate);
  return st;
}

// ---- the evaluator --------------------------------------------------------------------------

TraverseResult traverse(const World& world, const std::vector<Point3>& path, const TraverseOptions& o) {
  install_mujoco_handlers();
  const RobotSpec& robot = world.robot();
  const HeightField& hf = world.terrain();
  const double speed = o.speed > 0 ? o.speed : robot.speed;
  const double lookahead = o.lookahead > 0 ? o.lookahead : robot.lookahead;
  if (!(o.goal_tolerance > 0) || !(o.stuck_time > 0) || !(o.stuck_distance >= 0) || !(o.max_tilt > 0) ||
      !(o.length_step > 0) || !(o.sample_period >= 0) || !(o.time_limit >= 0) || !(o.progress_period > 0))
    throw std::invalid_argument("traverse: options out of range");
  if (!o.friction && !(o.friction_min > 0 && o.friction_max >= o.friction_min && std::isfinite(o.friction_max)))
    throw std::invalid_argument("traverse: friction range must satisfy 0 < min <= max");
  PathFollower follower(path, lookahead);

  TraverseResult res;
  res.friction = o.friction ? *o.friction : draw_friction(o.seed, o.friction_min, o.friction_max);
  if (!(res.friction > 0) || !std::isfinite(res.friction)) throw std::invalid_argument("traverse: friction must be > 0");
  res.feet = robot.feet;
  res.mass = robot.mass;
  res.start = {follower.points().front().x, follower.points().front().y};
  res.goal = {follower.points().back().x, follower.points().back().y};
  for (std::size_t k = 1; k < path.size(); ++k)
    res.path_length += std::sqrt((path[k].x - path[k - 1].x) * (path[k].x - path[k - 1].x) +
                                 (path[k].y - path[k - 1].y) * (path[k].y - path[k - 1].y) +
                                 (path[k].z - path[k - 1].z) * (path[k].z - path[k - 1].z));
  const double time_limit = o.time_limit > 0 ? o.time_limit : 3.0 * follower.length() / speed + 30.0;

  ModelPtr model = world.make_run_model(res.friction);
  mjModel* m = model.get();
  DataPtr data(mj_makeData(m));
  if (!data) throw PhysicsError("MuJoCo: cannot allocate the simulation data");
  mjData* d = data.get();
  std::unique_ptr<Controller> ctrl = make_controller(robot, m);
  const int trunk = world.trunk_body();
  const int free_q = m->jnt_qposadr[m->body_jntadr[trunk]], trunk_dof = m->jnt_dofadr[m->body_jntadr[trunk]];
  const int terrain = world.terrain_geom();
  const auto& feet = world.feet_geoms();
  const auto& foot_index = world.foot_index();
  const auto& fall_geom = world.fall_geom();

  // ---- spawn: keyframe 0 (or qpos0) for the joints, the trunk on the ground plane under it
  if (m->nkey > 0) mj_resetDataKeyframe(m, d, 0);
  else mj_resetData(m, d);
  mj_forward(m, d);
  double radius = 0;  // horizontal reach of the robot's geoms from the trunk origin
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] == 0) continue;
    radius = std::max(radius, std::hypot(d->geom_xpos[3 * g] - d->xpos[3 * trunk], d->geom_xpos[3 * g + 1] - d->xpos[3 * trunk + 1]) +
                                  m->geom_rbound[g]);
  }
  const double x0 = res.start.x, y0 = res.start.y, yaw0 = follower.initial_heading();
  // least-squares plane z = a + b (x - x0) + c (y - y0) through the vertices within `radius`
  double S[3][3] = {{0}}, rhs[3] = {0};
  const int span = static_cast<int>(std::ceil(radius / hf.resolution));
  std::vector<Point3> under;
  for (int i = -span; i <= span; ++i)
    for (int j = -span; j <= span; ++j) {
      const double x = x0 + i * hf.resolution, y = y0 + j * hf.resolution;
      if (std::hypot(x - x0, y - y0) > radius) continue;
      const double z = hf.vertex_height(x, y);
      under.push_back({x, y, z});
      const double v[3] = {1.0, x - x0, y - y0};
      for (int a = 0; a < 3; ++a) {
        rhs[a] += v[a] * z;
        for (int b = 0; b < 3; ++b) S[a][b] += v[a] * v[b];
      }
    }
  double plane[3] = {hf.vertex_height(x0, y0), 0.0, 0.0};
  {
    // solve S p = rhs (3 x 3, Cramer's rule; S is well conditioned for a disc of vertices)
    const auto det3 = [](const double A[3][3]) {
      return A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
             A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    };
    const double D = det3(S);
    if (std::abs(D) > 1e-12) {
      for (int k = 0; k < 3; ++k) {
        double A[3][3];
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) A[a][b] = b == k ? rhs[a] : S[a][b];
        plane[k] = det3(A) / D;
      }
    }
  }
  double above = 0;  // highest terrain point above the plane under the robot
  for (const Point3& p : under) above = std::max(above, p.z - (plane[0] + plane[1] * (p.x - x0) + plane[2] * (p.y - y0)));
  {
    mjtNum n[3] = {-plane[1], -plane[2], 1.0};
    mju_normalize3(n);
    mjtNum h[3] = {std::cos(yaw0), std::sin(yaw0), 0.0};
    mjtNum xb[3], yb[3];
    const mjtNum hn = mju_dot3(h, n);
    for (int k = 0; k < 3; ++k) xb[k] = h[k] - hn * n[k];
    mju_normalize3(xb);
    mju_cross(yb, n, xb);
    const mjtNum R[9] = {xb[0], yb[0], n[0], xb[1], yb[1], n[1], xb[2], yb[2], n[2]};
    mjtNum q[4];
    mju_mat2Quat(q, R);
    const double lift = robot.spawn_height + above + 0.005;
    d->qpos[free_q + 0] = x0 + lift * n[0];
    d->qpos[free_q + 1] = y0 + lift * n[1];
    d->qpos[free_q + 2] = plane[0] + lift * n[2];
    for (int k = 0; k < 4; ++k) d->qpos[free_q + 3 + k] = q[k];
  }
  mju_zero(d->qvel, m->nv);
  mj_forward(m, d);
  ctrl->reset(m, d);

  // ---- the loop
  const double dt = m->opt.timestep;
  const int ctrl_every = std::max(1, static_cast<int>(std::lround(ctrl->period() / dt)));
  const std::int64_t settle_steps = static_cast<std::int64_t>(std::lround(robot.settle_time / dt));
  const std::int64_t limit_steps = settle_steps + static_cast<std::int64_t>(std::ceil(time_limit / dt));
  const int sample_every = o.sample_period > 0 ? std::max(1, static_cast<int>(std::lround(o.sample_period / dt))) : 0;
  const int progress_every = std::max(1, static_cast<int>(std::lround(o.progress_period / dt)));
  res.settle_time = settle_steps * dt;
  const double gravity = mju_norm3(m->opt.gravity);
  std::vector<std::uint8_t> foot_touch(feet.size());
  std::vector<double> foot_slip(feet.size());
  std::vector<int> foot_n(feet.size());
  MotionCommand cmd;
  PathFollower::Step fstep;
  fstep.goal_distance = std::hypot(res.goal.x - x0, res.goal.y - y0);
  double s_mark = 0, t_mark = 0, ct_sum = 0;
  std::int64_t ct_n = 0;
  Point3 last_len{};
  bool started = false, done = false;
  const auto finish = [&](Outcome out, std::string detail) {
    res.outcome = out;
    res.detail = std::move(detail);
    done = true;
  };

  for (std::int64_t step = 0;; ++step) {
    const double t = (step - settle_steps) * dt;  // < 0 while settling
    const bool running = step >= settle_steps;
    mj_step1(m, d);
    if (d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number + d->warning[mjWARN_BADQACC].number > 0) {
      finish(Outcome::Unstable, "MuJoCo reset a diverging state");
      res.time = std::max(0.0, t);
      res.steps = step + 1;
      break;
    }
    const mjtNum* tp = d->xpos + 3 * trunk;
    const Attitude att = attitude(d->xmat + 9 * trunk);
    if (running && !started) {
      started = true;
      last_len = {tp[0], tp[1], tp[2]};
    }
    // contacts: falls, feet on the ground, slip
    std::fill(foot_touch.begin(), foot_touch.end(), 0);
    std::fill(foot_slip.begin(), foot_slip.end(), 0.0);
    std::fill(foot_n.begin(), foot_n.end(), 0);
    int fall_g = -1;
    bool on_filled = false, body_touch = false;
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& c = d->contact[i];
      int other;
      if (c.geom1 == terrain) other = c.geom2;
      else if (c.geom2 == terrain) other = c.geom1;
      else continue;
      if (fall_geom[other]) fall_g = other;
      const int fi = foot_index[other];
      if (fi < 0) {
        body_touch = true;
        continue;
      }
      // velocity of the foot's material point at the contact, tangential to the contact
      mjtNum vel[6];
      mj_objectVelocity(m, d, mjOBJ_GEOM, other, vel, 0);
      mjtNum r[3], w_x_r[3], v[3];
      mju_sub3(r, c.pos, d->geom_xpos + 3 * other);
      mju_cross(w_x_r, vel, r);
      mju_add3(v, vel + 3, w_x_r);
      const mjtNum vn = mju_dot3(v, c.frame);
      mjtNum vt[3];
      mju_addScl3(vt, v, c.frame, -vn);
      foot_slip[fi] += mju_norm3(vt);
      ++foot_n[fi];
      foot_touch[fi] = 1;
      if (!on_filled && hf.on_filled_cell(c.pos[0], c.pos[1])) on_filled = true;
    }
    double slip_rate = 0;
    for (std::size_t k = 0; k < feet.size(); ++k)
      if (foot_n[k] > 0) slip_rate += foot_slip[k] / foot_n[k];

    // outcomes that do not wait for the controller
    if (fall_g >= 0) {
      finish(Outcome::Fell, std::string(mj_id2name(m, mjOBJ_BODY, m->geom_bodyid[fall_g])) + " touched the ground" +
                                (running ? "" : " while settling"));
    } else if (att.tilt > o.max_tilt) {
      finish(Outcome::Fell, fmt1("tilt %.1f deg", att.tilt * 180 / kPi) + (running ? "" : " while settling"));
    } else if (!hf.map_box.contains({tp[0], tp[1]})) {
      finish(Outcome::LeftMap, fmt1("trunk at x = %.2f", tp[0]) + fmt1(", y = %.2f m", tp[1]));
    }

    if (running) {
      res.slip += slip_rate * dt;
      if (on_filled) res.filled_contact_time += dt;
      if (body_touch) res.body_contact_time += dt;
      res.peak_roll = std::max(res.peak_roll, std::abs(att.roll));
      res.peak_pitch = std::max(res.peak_pitch, std::abs(att.pitch));
      res.peak_tilt = std::max(res.peak_tilt, att.tilt);
      res.peak_speed = std::max(res.peak_speed, mju_norm3(d->qvel + trunk_dof));
      const double dl = std::hypot(tp[0] - last_len.x, tp[1] - last_len.y);
      if (dl >= o.length_step) {
        res.travelled += std::sqrt(dl * dl + (tp[2] - last_len.z) * (tp[2] - last_len.z));
        last_len = {tp[0], tp[1], tp[2]};
      }
    }
    if (step % ctrl_every == 0) {
      if (running) {
        fstep = follower.update({tp[0], tp[1]}, att.yaw, speed, robot.yaw_rate);
        cmd = fstep.cmd;
        ct_sum += fstep.cross_track;
        ++ct_n;
        res.cross_track_max = std::max(res.cross_track_max, fstep.cross_track);
        res.progress = std::max(res.progress, fstep.s);
        if (!done) {
          if (fstep.goal_distance <= o.goal_tolerance) {
            finish(Outcome::Reached, fmt1("within %.2f m of the goal", fstep.goal_distance));
          } else if (fstep.s > s_mark + o.stuck_distance) {
            s_mark = fstep.s;
            t_mark = t;
          } else if (t - t_mark > o.stuck_time) {
            finish(Outcome::Stuck, fmt1("no progress for %.0f s", o.stuck_time) + fmt1(" at %.2f m along the path", fstep.s));
          }
        }
      } else {
        cmd = MotionCommand{};
      }
      if (!done) ctrl->control(m, d, cmd);
    }
    if (!done && step + 1 >= limit_steps) finish(Outcome::Timeout, fmt1("time limit %.0f s", time_limit));

    if (sample_every && ((step - settle_steps) % sample_every == 0 || done)) {
      TrajectorySample s;
      s.t = t;
      s.trunk = {tp[0], tp[1], tp[2]};
      s.roll = att.roll;
      s.pitch = att.pitch;
      s.yaw = att.yaw;
      s.speed = mju_norm3(d->qvel + trunk_dof);
      s.slip_rate = slip_rate;
      s.s = fstep.s;
      s.cross_track = fstep.cross_track;
      s.feet.reserve(feet.size());
      for (std::size_t k = 0; k < feet.size(); ++k) {
        const mjtNum* g = d->geom_xpos + 3 * feet[k];
        s.feet.push_back({g[0], g[1], g[2]});
        if (foot_touch[k]) s.contacts |= 1u << std::min<std::size_t>(k, 31);
      }
      res.trajectory.push_back(std::move(s));
    }
    if (running && o.progress && (step - settle_steps) % progress_every == 0)
      o.progress({t, res.progress, follower.length()});
    res.steps = step + 1;
    if (done) {
      res.time = std::max(0.0, t);
      res.goal_distance = std::hypot(tp[0] - res.goal.x, tp[1] - res.goal.y);
      if (started) {  // the last piece of the trunk's track
        const double dl = std::hypot(tp[0] - last_len.x, tp[1] - last_len.y);
        res.travelled += std::sqrt(dl * dl + (tp[2] - last_len.z) * (tp[2] - last_len.z));
      }
      break;
    }
    mj_step2(m, d);
    if (running)
      for (int a = 0; a < m->nu; ++a) res.energy += std::abs(d->actuator_force[a] * d->actuator_velocity[a]) * dt;
  }
  res.contact_overflows = d->warning[mjWARN_CONTACTFULL].number + d->warning[mjWARN_CNSTRFULL].number;
  res.cross_track_mean = ct_n ? ct_sum / ct_n : 0.0;
  res.T = res.travelled > 0 ? std::max(0.0, (res.travelled - res.path_length) / res.travelled) : 0.0;
  res.path_length_to_stop = follower.length3d(fstep.s);
  res.T_stop = res.travelled > 0 ? std::max(0.0, (res.travelled - res.path_length_to_stop) / res.travelled) : 0.0;
  res.cot = res.travelled > 0 && res.mass > 0 ? res.energy / (res.mass * gravity * res.travelled) : 0.0;
  res.speed_mean = res.time > 0 ? res.travelled / res.time : 0.0;
  return res;
}

}  // namespace trg::physics
