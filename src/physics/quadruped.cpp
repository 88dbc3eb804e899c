// trg physics: the quadruped's trotting controller (see quadruped.hpp for what it does).
#include "physics/quadruped.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace trg::physics {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using RowMat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

constexpr const char* kLegNames[4] = {"FR", "FL", "RR", "RL"};
constexpr double kPhaseOffset[4] = {0.0, 0.5, 0.5, 0.0};  // diagonal pairs FR+RL, FL+RR
constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.81;

Matrix3d skew(const Vector3d& v) {
  Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix(); }
Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix(); }
Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix(); }

double clampd(double v, double lo, double hi) { return std::min(std::max(v, lo), hi); }

int need_id(const mjModel* m, mjtObj type, const std::string& name, const char* what) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0)
    throw PhysicsError("quadruped controller: the model has no " + std::string(what) + " '" + name + "'");
  return id;
}

/// Stance forces: minimise |A f - b|_S^2 + alpha |f|^2, where A f is the wrench of the feet's
/// forces about the CoM (r_i the feet relative to the CoM), over friction pyramids: per foot,
/// with unit normal n and tangents t1 (along `heading` in the contact plane) and t2,
/// |t_k . f| <= mu n . f and fmin <= n . f <= fmax. A primal active-set method from a strictly
/// feasible start (a small push along each normal): exact in a few iterations for these sizes
/// (at most 12 unknowns, 24 constraints). Returns the number of iterations.
int solve_forces(int n, const Vector3d* r, const Vector3d* normal, const double* fmax, double fmin, double mu,
                 const Vector3d& heading, const Eigen::Matrix<double, 6, 1>& b, const Eigen::Matrix<double, 6, 1>& w,
                 Vector3d* f) {
  using MatX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 36, 36>;
  using VecX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 36, 1>;
  const int nv = 3 * n;
  Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, 12> A(6, nv);
  for (int i = 0; i < n; ++i) {
    A.block<3, 3>(0, 3 * i).setIdentity();
    A.block<3, 3>(3, 3 * i) = skew(r[i]);
  }
  const double alpha = 1e-3;
  MatX H = A.transpose() * w.asDiagonal() * A;
  H.diagonal().array() += alpha;
  const VecX g = A.transpose() * (w.asDiagonal() * b);
  // constraints C x <= d: 6 per foot
  const int nc = 6 * n;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 24, 12> C = Eigen::MatrixXd::Zero(nc, nv);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 24, 1> dv(nc);
  VecX x(nv);
  for (int i = 0; i < n; ++i) {
    const Vector3d& nn = normal[i];
    Vector3d t1 = heading - heading.dot(nn) * nn;
    if (t1.norm() < 1e-6) t1 = Vector3d::UnitX() - nn.x() * nn;
    t1.normalize();
    const Vector3d t2 = nn.cross(t1);
    const Vector3d rows[6] = {t1 - mu * nn, -t1 - mu * nn, t2 - mu * nn, -t2 - mu * nn, -nn, nn};
    const double rhs[6] = {0, 0, 0, 0, -fmin, fmax[i]};
    for (int k = 0; k < 6; ++k) {
      C.block<1, 3>(6 * i + k, 3 * i) = rows[k].transpose();
      dv[6 * i + k] = rhs[k];
    }
    x.segment<3>(3 * i) = (fmin + 0.05 * (fmax[i] - fmin)) * nn;  // strictly inside
  }
  int work[36];
  int nw = 0;
  auto in_work = [&](int j) { return std::find(work, work + nw, j) != work + nw; };
  int it = 0;
  for (; it < 60; ++it) {
    // equality-constrained step: [H C_W'; C_W 0] [p; lambda] = [g - H x; 0]
    const int m = nv + nw;
    MatX K = MatX::Zero(m, m);
    K.topLeftCorner(nv, nv) = H;
    for (int k = 0; k < nw; ++k) {
      K.block(nv + k, 0, 1, nv) = C.row(work[k]);
      K.block(0, nv + k, nv, 1) = C.row(work[k]).transpose();
    }
    VecX rhs = VecX::Zero(m);
    rhs.head(nv) = g - H * x;
    const VecX sol = K.fullPivLu().solve(rhs);
    const VecX p = sol.head(nv);
    if (p.norm() < 1e-9) {
      int worst = -1;
      double lmin = -1e-9;
      for (int k = 0; k < nw; ++k)
        if (sol[nv + k] < lmin) {
          lmin = sol[nv + k];
          worst = k;
        }
      if (worst < 0) break;  // optimal
      work[worst] = work[--nw];
      continue;
    }
    double step = 1;
    int block = -1;
    for (int j = 0; j < nc; ++j) {
      if (in_work(j)) continue;
      const double cp = C.row(j).dot(p);
      if (cp > 1e-12) {
        const double sj = (dv[j] - C.row(j).dot(x)) / cp;
        if (sj < step) {
          step = std::max(sj, 0.0);
          block = j;
        }
      }
    }
    x += step * p;
    if (block >= 0 && nw < 36) work[nw++] = block;
  }
  for (int i = 0; i < n; ++i) f[i] = x.segment<3>(3 * i);
  return it;
}

/// Cycloid from 0 to 1 over s in [0, 1] with zero slope at both ends, and its derivative.
double cycloid(double s) { return s - std::sin(2 * kPi * s) / (2 * kPi); }
double cycloid_d(double s) { return 1 - std::cos(2 * kPi * s); }

}  // namespace

QuadrupedController::QuadrupedController(QuadrupedParams params) : params_(params) {
  if (!(params_.control_period > 0) || !(params_.gait_period > 0) || !(params_.duty > 0.3) ||
      !(params_.duty < 0.95))
    throw std::invalid_argument("quadruped controller: control_period and gait_period must be > 0 and duty in (0.3, 0.95)");
}

void QuadrupedController::reset(const mjModel* m, mjData* d) {
  trunk_ = need_id(m, mjOBJ_BODY, "trunk", "body");
  const int root = m->body_jntadr[trunk_];
  if (root < 0 || m->jnt_type[root] != mjJNT_FREE)
    throw PhysicsError("quadruped controller: body 'trunk' has no free joint");
  root_qadr_ = m->jnt_qposadr[root];
  root_dadr_ = m->jnt_dofadr[root];
  static const char* kJoint[3] = {"_hip_joint", "_thigh_joint", "_calf_joint"};
  for (int i = 0; i < 4; ++i) {
    Leg& leg = legs_[i];
    leg = Leg{};
    const std::string name = kLegNames[i];
    int jid[3];
    for (int k = 0; k < 3; ++k) {
      jid[k] = need_id(m, mjOBJ_JOINT, name + kJoint[k], "joint");
      if (m->jnt_type[jid[k]] != mjJNT_HINGE)
        throw PhysicsError("quadruped controller: joint '" + name + kJoint[k] + "' is not a hinge");
      leg.qadr[k] = m->jnt_qposadr[jid[k]];
      leg.dadr[k] = m->jnt_dofadr[jid[k]];
      leg.act[k] = -1;
      for (int a = 0; a < m->nu; ++a)
        if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == jid[k]) leg.act[k] = a;
      if (leg.act[k] < 0)
        throw PhysicsError("quadruped controller: no actuator drives joint '" + name + kJoint[k] + "'");
    }
    leg.hip_body = m->jnt_bodyid[jid[0]];
    const int thigh_body = m->jnt_bodyid[jid[1]];
    const int calf_body = m->jnt_bodyid[jid[2]];
    leg.foot_site = need_id(m, mjOBJ_SITE, name + "_foot", "site");
    leg.foot_geom = need_id(m, mjOBJ_GEOM, name + "_foot", "geom");
    if (m->body_parentid[leg.hip_body] != trunk_ || m->body_parentid[thigh_body] != leg.hip_body ||
        m->body_parentid[calf_body] != thigh_body || m->site_bodyid[leg.foot_site] != calf_body)
      throw PhysicsError("quadruped controller: leg " + name + " is not trunk > hip > thigh > calf > foot");
    // geometry (the analytic inverse kinematics assumes the model's layout: thigh joint offset
    // sideways from the abduction axis, knee straight below the thigh joint, foot below the knee)
    const mjtNum* hp = m->body_pos + 3 * leg.hip_body;
    const mjtNum* tp = m->body_pos + 3 * thigh_body;
    leg.thigh_dy = tp[1];
    leg.shoulder = Vector3d(hp[0] + tp[0], hp[1] + tp[1], hp[2] + tp[2]);
    l1_ = -m->body_pos[3 * calf_body + 2];
    l2_ = -m->site_pos[3 * leg.foot_site + 2];
    foot_radius_ = m->geom_size[3 * leg.foot_geom];
  }
  if (!(l1_ > 0.05) || !(l2_ > 0.05))
    throw PhysicsError("quadruped controller: leg segments must point down (calf body and foot site below their joints)");

  // mass and inertia about the CoM (trunk frame) in the current posture
  mass_ = 0;
  Vector3d com = Vector3d::Zero();
  for (int b = 1; b < m->nbody; ++b)
    if (m->body_rootid[b] == trunk_) {
      mass_ += m->body_mass[b];
      com += m->body_mass[b] * Vector3d(d->xipos + 3 * b);
    }
  com /= mass_;
  Matrix3d I = Matrix3d::Zero();
  for (int b = 1; b < m->nbody; ++b)
    if (m->body_rootid[b] == trunk_) {
      const Eigen::Map<const RowMat3> Rb(d->ximat + 9 * b);
      const Vector3d rb = Vector3d(d->xipos + 3 * b) - com;
      I += Rb * Vector3d(m->body_inertia + 3 * b).asDiagonal() * Rb.transpose() +
           m->body_mass[b] * (rb.squaredNorm() * Matrix3d::Identity() - rb * rb.transpose());
    }
  const Eigen::Map<const RowMat3> R(d->xmat + 9 * trunk_);
  inertia_ = R.transpose() * I * R;

  // the ground the swing feet look at: every geom outside the robot that its feet collide with
  terrain_geoms_.clear();
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->body_rootid[m->geom_bodyid[g]] == trunk_) continue;
    const int fg = legs_[0].foot_geom;
    if ((m->geom_contype[g] & m->geom_conaffinity[fg]) || (m->geom_contype[fg] & m->geom_conaffinity[g]))
      terrain_geoms_.push_back(g);
  }
  jac_.assign(3 * m->nv, 0.0);
  steps_ = 0;
  gait_phase_ = 0;
  stood_ = false;
  disturbance_.setZero();
  commanded_sum_.setZero();
  commanded_stance_ = false;
  v_com_prev_.setZero();
  state_ = QuadrupedState{};
  v_cmd_.setZero();
  yaw_rate_cmd_ = 0;
  yaw_des_ = std::atan2(R(1, 0), R(0, 0));
  p_des_ = Vector3d(d->subtree_com[3 * trunk_], d->subtree_com[3 * trunk_ + 1], d->xpos[3 * trunk_ + 2]);
  // the initial ground plane: under the feet as they are
  for (Leg& leg : legs_) {
    leg.touchdown = Vector3d(d->site_xpos + 3 * leg.foot_site) - foot_radius_ * Vector3d::UnitZ();
    leg.target = leg.liftoff = Vector3d(d->site_xpos + 3 * leg.foot_site);
    leg.q_spawn = Vector3d(d->qpos[leg.qadr[0]], d->qpos[leg.qadr[1]], d->qpos[leg.qadr[2]]);
    leg.mode = LegMode::Stance;
  }
  fit_ground();
  slope_a_ = fit_a_;
  slope_b_ = fit_b_;
}

void QuadrupedController::read_contacts(const mjModel* m, const mjData* d) {
  for (Leg& leg : legs_) leg.contact = false;
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    for (Leg& leg : legs_) {
      int other = -1;
      double sign = 1;
      if (con.geom1 == leg.foot_geom) {
        other = con.geom2;
        sign = -1;  // the normal points from geom1 to geom2: from the foot into the ground
      } else if (con.geom2 == leg.foot_geom) {
        other = con.geom1;
      }
      if (other < 0 || m->body_rootid[m->geom_bodyid[other]] == trunk_) continue;
      if (con.dist > 0.002) continue;  // inside the margin but not touching
      leg.contact = true;
      leg.contact_normal = sign * Vector3d(con.frame[0], con.frame[1], con.frame[2]);
    }
  }
}

void QuadrupedController::fit_ground() {
  // least-squares plane z = a x + b y + c through the four last touchdown points
  double xc = 0, yc = 0, zc = 0;
  for (const Leg& leg : legs_) {
    xc += leg.touchdown.x();
    yc += leg.touchdown.y();
    zc += leg.touchdown.z();
  }
  xc /= 4;
  yc /= 4;
  zc /= 4;
  Eigen::Matrix2d N = Eigen::Matrix2d::Zero();
  Eigen::Vector2d r = Eigen::Vector2d::Zero();
  for (const Leg& leg : legs_) {
    const Eigen::Vector2d p(leg.touchdown.x() - xc, leg.touchdown.y() - yc);
    N += p * p.transpose();
    r += p * (leg.touchdown.z() - zc);
  }
  N.diagonal().array() += 1e-6;
  const Eigen::Vector2d ab = N.ldlt().solve(r);
  fit_a_ = clampd(ab.x(), -1.5, 1.5);
  fit_b_ = clampd(ab.y(), -1.5, 1.5);
  xc_ = xc;
  yc_ = yc;
  zc_ = zc;
}

double QuadrupedController::ground_z(double x, double y) const {
  return zc_ + slope_a_ * (x - xc_) + slope_b_ * (y - yc_);
}

double QuadrupedController::terrain_height(const mjModel* m, const mjData* d, double x, double y, double fallback) const {
  if (terrain_geoms_.empty()) return fallback;
  const mjtNum top = std::max(fallback, d->xpos[3 * trunk_ + 2]) + 1.0;
  const mjtNum pnt[3] = {x, y, top}, vec[3] = {0, 0, -1};
  double best = -1;
  for (int g : terrain_geoms_) {
    double dist;
    if (m->geom_type[g] == mjGEOM_HFIELD)
      dist = mj_rayHfield(m, d, g, pnt, vec);
    else if (m->geom_type[g] == mjGEOM_MESH)
      dist = mj_rayMesh(m, d, g, pnt, vec);
    else
      dist = mju_rayGeom(d->geom_xpos + 3 * g, d->geom_xmat + 9 * g, m->geom_size + 3 * g, pnt, vec, m->geom_type[g]);
    if (dist >= 0 && (best < 0 || dist < best)) best = dist;
  }
  return best >= 0 ? top - best : fallback;
}

Vector3d QuadrupedController::leg_ik(const Leg& leg, const Vector3d& p) const {
  // p: foot centre relative to the abduction joint, trunk axes
  const double dy = leg.thigh_dy;
  const double r2 = p.y() * p.y() + p.z() * p.z();
  const double zz = -std::sqrt(std::max(r2 - dy * dy, 1e-4));  // leg length in the leg plane
  const double q0 = std::atan2(p.z(), p.y()) - std::atan2(zz, dy);
  const double lmax = l1_ + l2_ - 1e-3, lmin = std::abs(l1_ - l2_) + 0.05;
  double L = std::sqrt(p.x() * p.x() + zz * zz);
  double px = p.x();
  if (L > lmax || L < lmin) {
    const double s = clampd(L, lmin, lmax) / L;
    px *= s;
    L = clampd(L, lmin, lmax);
  }
  const double zs = -std::sqrt(std::max(L * L - px * px, 0.0));
  const double c2 = clampd((L * L - l1_ * l1_ - l2_ * l2_) / (2 * l1_ * l2_), -1.0, 1.0);
  const double q2 = -std::acos(c2);
  const double q1 = std::atan2(-px, -zs) - std::atan2(l2_ * std::sin(q2), l1_ + l2_ * std::cos(q2));
  return Vector3d(q0, q1, q2);
}

void QuadrupedController::control(const mjModel* m, mjData* d, const MotionCommand& cmd_in) {
  const QuadrupedParams& P = params_;
  const double dt = P.control_period;
  const double t = steps_ * dt;
  ++steps_;

  // --- state -------------------------------------------------------------------------------
  const Eigen::Map<const RowMat3> Rm(d->xmat + 9 * trunk_);
  const Matrix3d R = Rm;
  const Vector3d p(d->xpos + 3 * trunk_);
  const Vector3d com(d->subtree_com + 3 * trunk_);
  const Vector3d v(d->qvel + root_dadr_);
  const Vector3d omega = R * Vector3d(d->qvel + root_dadr_ + 3);  // free joint: local frame
  const double yaw = std::atan2(R(1, 0), R(0, 0));
  read_contacts(m, d);

  // --- force disturbance observer: what the feet really exerted (from the CoM's acceleration)
  // minus what was commanded at the previous step, low-pass filtered
  mj_subtreeVel(m, d);
  const Vector3d v_com(d->subtree_linvel + 3 * trunk_);
  if (steps_ > 1 && commanded_stance_) {
    const Vector3d exerted = mass_ * ((v_com - v_com_prev_) / dt + Vector3d(0, 0, kGravity));
    // horizontal only: the height loop needs no help, and a vertical estimate would fight it
    Vector3d e = exerted - commanded_sum_ - disturbance_;
    e.z() = -disturbance_.z();
    disturbance_ += std::min(1.0, dt / P.observer_time) * e;
    const double cap = P.observer_cap * mass_ * kGravity;
    if (disturbance_.norm() > cap) disturbance_ *= cap / disturbance_.norm();
  }
  v_com_prev_ = v_com;

  // --- command: clamp and rate-limit ---------------------------------------------------------
  const bool walking = t >= P.settle_time;
  Vector3d target(clampd(cmd_in.v_forward, -0.5 * P.max_speed, P.max_speed),
                  clampd(cmd_in.v_lateral, -P.max_lateral, P.max_lateral), 0);
  double target_wz = clampd(cmd_in.yaw_rate, -P.max_yaw_rate, P.max_yaw_rate);
  if (!walking || !std::isfinite(target.x()) || !std::isfinite(target.y()) || !std::isfinite(target_wz)) {
    target.setZero();
    target_wz = 0;
  }
  const Vector3d dv = target - v_cmd_;
  const double dvn = dv.norm(), dv_max = P.max_accel * dt;
  v_cmd_ += dvn > dv_max ? Vector3d(dv * (dv_max / dvn)) : dv;
  yaw_rate_cmd_ += clampd(target_wz - yaw_rate_cmd_, -P.max_yaw_accel * dt, P.max_yaw_accel * dt);

  // --- stand-up: joint PD to the standing posture until three feet are down -----------------------
  if (!stood_) {
    int down = 0;
    for (const Leg& leg : legs_) down += leg.contact ? 1 : 0;
    stood_ = (t >= 0.1 && down >= 3) || t >= P.stand_up_time;
  }

  // --- gait schedule and contact events ------------------------------------------------------
  const double T = P.gait_period, duty = P.duty;
  const double t_stance = duty * T, t_swing = (1 - duty) * T;
  // the gait clock waits (up to max_wait) while a foot that should be down has not found the
  // ground: its diagonal partner then keeps the stance instead of lifting off into a one-foot support
  bool waiting = false;
  for (const Leg& leg : legs_) waiting = waiting || (leg.mode == LegMode::Late && leg.late_time < P.max_wait);
  if (walking && !waiting) gait_phase_ = std::fmod(gait_phase_ + dt / T, 1.0);
  const double phase = walking ? gait_phase_ : 0.0;
  bool touched = false;
  for (int i = 0; i < 4; ++i) {
    Leg& leg = legs_[i];
    const double ph = walking ? std::fmod(phase + kPhaseOffset[i], 1.0) : 0.0;
    const bool sched_stance = ph < duty;
    const bool up_normal = leg.contact && leg.contact_normal.z() > 0.5;
    // a stance foot that has lost the ground (slid off an edge, lifted by a roll) reaches for it
    leg.air_time = leg.contact ? 0.0 : leg.air_time + dt;
    if (stood_ && leg.mode == LegMode::Stance && leg.air_time > 0.03 && (!walking || sched_stance)) {
      leg.mode = LegMode::Late;
      leg.late_time = 0;
      leg.target = Vector3d(d->site_xpos + 3 * leg.foot_site);
      leg.target.z() = ground_z(leg.target.x(), leg.target.y()) + foot_radius_;
    }
    if (!walking) {
      if (!stood_) {
        leg.mode = LegMode::Stance;
      } else if (leg.mode == LegMode::Late) {
        leg.late_time += dt;
        if (up_normal) leg.mode = LegMode::Stance;
      } else {
        leg.mode = LegMode::Stance;
      }
    } else if (sched_stance) {
      if (leg.mode == LegMode::Swing) {  // scheduled touchdown
        leg.mode = up_normal ? LegMode::Stance : LegMode::Late;
        leg.late_time = 0;
        if (up_normal) touched = true;
      } else if (leg.mode == LegMode::Late) {
        leg.late_time += dt;
        if (up_normal) {
          leg.mode = LegMode::Stance;
          touched = true;
        }
      }
    } else {
      const double s = (ph - duty) / (1 - duty);
      if (leg.sched_stance) {  // scheduled lift-off
        leg.mode = LegMode::Swing;
        leg.liftoff = Vector3d(d->site_xpos + 3 * leg.foot_site);
      } else if (leg.mode == LegMode::Swing && s > 0.6 && up_normal) {
        leg.mode = LegMode::Stance;  // early touchdown
        touched = true;
      }
    }
    leg.sched_stance = !walking || sched_stance;
    leg.stance_time = leg.mode == LegMode::Stance ? leg.stance_time + dt : 0.0;
  }
  if (!walking) {  // standing: the plane under the feet as they touch
    for (Leg& leg : legs_)
      if (leg.contact) {
        leg.touchdown = Vector3d(d->site_xpos + 3 * leg.foot_site) - foot_radius_ * leg.contact_normal;
        touched = true;
      }
  }
  if (touched) {  // a foot landed: refresh the touchdown points of the feet on the ground, refit
    for (Leg& leg : legs_)
      if (leg.mode == LegMode::Stance && leg.contact)
        leg.touchdown = Vector3d(d->site_xpos + 3 * leg.foot_site) - foot_radius_ * leg.contact_normal;
    fit_ground();
  }
  // the slope follows the fitted plane smoothly
  const double a_f = std::min(1.0, dt / 0.15);
  slope_a_ += a_f * (fit_a_ - slope_a_);
  slope_b_ += a_f * (fit_b_ - slope_b_);
  const Vector3d n_ground = Vector3d(-slope_a_, -slope_b_, 1).normalized();

  // --- desired trunk motion --------------------------------------------------------------------
  const Vector3d head(std::cos(yaw), std::sin(yaw), 0), left(-std::sin(yaw), std::cos(yaw), 0);
  Vector3d v_des = v_cmd_.x() * head + v_cmd_.y() * left;
  v_des.z() = slope_a_ * v_des.x() + slope_b_ * v_des.y();
  yaw_des_ += yaw_rate_cmd_ * dt;
  const double yaw_err = std::remainder(yaw_des_ - yaw, 2 * kPi);
  yaw_des_ = yaw + clampd(yaw_err, -0.3, 0.3);
  p_des_.head<2>() += v_des.head<2>() * dt;
  if (!walking && stood_) {  // standing: bring the CoM over the feet's centroid
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (const Leg& leg : legs_) centre += Eigen::Vector2d(d->site_xpos[3 * leg.foot_site], d->site_xpos[3 * leg.foot_site + 1]);
    centre /= 4;
    const Eigen::Vector2d e = centre - p_des_.head<2>();
    const double step = 0.2 * dt;
    p_des_.head<2>() += e.norm() > step ? Eigen::Vector2d(e * (step / e.norm())) : e;
  }
  // the CoM's xy and the trunk origin's height are controlled
  for (int k = 0; k < 2; ++k) p_des_[k] = com[k] + clampd(p_des_[k] - com[k], -0.1, 0.1);
  const double z_ground = ground_z(p.x(), p.y());
  // height: held while settling on the joints, then rate-limited towards body_height above the plane
  if (!stood_)
    p_des_.z() = p.z();
  else
    p_des_.z() += clampd(z_ground + P.body_height - p_des_.z(), -0.3 * dt, 0.3 * dt);
  const double s_fwd = slope_a_ * head.x() + slope_b_ * head.y();
  const double s_lat = slope_a_ * left.x() + slope_b_ * left.y();
  const double pitch_des = clampd(-std::atan(s_fwd), -P.max_tilt, P.max_tilt);
  const double roll_des = clampd(std::atan(s_lat), -P.max_tilt, P.max_tilt);
  const Matrix3d R_des = rot_z(yaw_des_) * rot_y(pitch_des) * rot_x(roll_des);
  const Eigen::AngleAxisd err_aa(R_des * R.transpose());
  const Vector3d e_R = err_aa.angle() * err_aa.axis();
  const Vector3d omega_des(0, 0, yaw_rate_cmd_);

  // --- stance: desired wrench, forces, torques --------------------------------------------------
  Vector3d acc(P.kp_xy * (p_des_.x() - com.x()) + P.kd_xy * (v_des.x() - v.x()),
               P.kp_xy * (p_des_.y() - com.y()) + P.kd_xy * (v_des.y() - v.y()),
               P.kp_z * (p_des_.z() - p.z()) + P.kd_z * (v_des.z() - v.z()));
  const Vector3d F = mass_ * (acc + Vector3d(0, 0, kGravity));
  const Matrix3d I_world = R * inertia_ * R.transpose();
  const Vector3d tau = I_world * (P.kp_att * e_R + P.kd_att * (omega_des - omega));
  Eigen::Matrix<double, 6, 1> wrench;
  wrench << F, tau;

  int n = 0, idx[4];
  Vector3d r[4], nrm[4], f[4];
  double fmax[4];
  for (int i = 0; i < 4; ++i) {
    const Leg& leg = legs_[i];
    if (leg.mode != LegMode::Stance) continue;
    idx[n] = i;
    r[n] = Vector3d(d->site_xpos + 3 * leg.foot_site) - com;
    nrm[n] = leg.contact && leg.contact_normal.z() > 0.5 ? leg.contact_normal : n_ground;
    // a foot that just landed takes its load over a few steps (less slip at touchdown)
    fmax[n] = P.fz_max * std::clamp(0.2 + 0.8 * leg.stance_time / P.load_time, 0.2, 1.0);
    ++n;
  }
  for (Leg& leg : legs_) leg.force.setZero();
  state_.qp_iterations = 0;
  if (n > 0) {
    Eigen::Matrix<double, 6, 1> weights;
    weights << P.w_force, P.w_force, P.w_force, P.w_torque, P.w_torque, P.w_torque;
    state_.qp_iterations = solve_forces(n, r, nrm, fmax, P.fz_min, P.mu, head, wrench, weights, f);
    // the legs' own dynamics make the feet's forces differ from the commanded ones by a force
    // the observer estimates; the QP chose the forces the feet should really exert
    double fz_sum = 0;
    for (int k = 0; k < n; ++k) fz_sum += std::max(f[k].dot(nrm[k]), 0.0);
    for (int k = 0; k < n; ++k)
      legs_[idx[k]].force = f[k] - disturbance_ * (fz_sum > 1e-6 ? std::max(f[k].dot(nrm[k]), 0.0) / fz_sum : 1.0 / n);
    Eigen::Matrix<double, 6, 1> got = Eigen::Matrix<double, 6, 1>::Zero();
    for (int k = 0; k < n; ++k) {
      got.head<3>() += f[k];
      got.tail<3>() += r[k].cross(f[k]);
    }
    state_.wrench_error = wrench - got;
  } else {
    state_.wrench_error = wrench;
  }

  commanded_sum_.setZero();
  for (const Leg& leg : legs_) commanded_sum_ += leg.force;
  commanded_stance_ = n > 0 && stood_;
  if (!stood_) disturbance_.setZero();
  state_.disturbance = disturbance_;

  // --- per leg: torques ---------------------------------------------------------------------
  const double* qvel = d->qvel;
  state_.swing_error.fill(0.0);
  for (int i = 0; i < 4; ++i) {
    Leg& leg = legs_[i];
    mj_jac(m, d, jac_.data(), nullptr, d->site_xpos + 3 * leg.foot_site, m->site_bodyid[leg.foot_site]);
    Matrix3d J;  // foot point velocity per leg joint velocity (world)
    for (int row = 0; row < 3; ++row)
      for (int k = 0; k < 3; ++k) J(row, k) = jac_[row * m->nv + leg.dadr[k]];
    Vector3d qd(qvel[leg.dadr[0]], qvel[leg.dadr[1]], qvel[leg.dadr[2]]);
    Vector3d q(d->qpos[leg.qadr[0]], d->qpos[leg.qadr[1]], d->qpos[leg.qadr[2]]);
    Vector3d torque = Vector3d::Zero();
    if (!stood_) {
      // settling: joint PD to a standing posture whatever the spawn posture was: each foot
      // straight below its shoulder (world vertical, so that the feet surround the CoM on a
      // slope too) on the terrain, else the home posture
      Vector3d q_stand(home_[0], home_[1], home_[2]);
      if (P.terrain_scan && !terrain_geoms_.empty()) {
        Vector3d foot = p + R * leg.shoulder;
        foot.head<2>() += (com - p).head<2>();
        foot.z() = terrain_height(m, d, foot.x(), foot.y(), foot.z() - P.body_height) + foot_radius_;
        foot.z() = std::max(foot.z(), p.z() - (l1_ + l2_) * 0.9);
        q_stand = leg_ik(leg, R.transpose() * (foot - Vector3d(d->xpos + 3 * leg.hip_body)));
      }
      // blended in from the spawn posture over the first 0.15 s (no kick on a rough spawn)
      const double a = std::min(1.0, t / 0.15);
      q_stand = (1 - a) * leg.q_spawn + a * q_stand;
      torque = P.kp_swing * (q_stand - q) - P.kd_swing * qd;
    } else if (leg.mode == LegMode::Stance) {
      // the force at the foot, plus what holds the leg's own links (gravity, Coriolis)
      torque = -J.transpose() * leg.force;
      for (int k = 0; k < 3; ++k) torque[k] += d->qfrc_bias[leg.dadr[k]];
      // and damping of the foot's own velocity (world): a landed foot stops instead of sliding
      Vector3d v_foot = Vector3d::Zero();
      for (int row = 0; row < 3; ++row)
        for (int k = 0; k < m->nv; ++k) v_foot[row] += jac_[row * m->nv + k] * qvel[k];
      torque -= J.transpose() * (P.kd_stance_foot * v_foot);
    } else {
      const Vector3d p_foot(d->site_xpos + 3 * leg.foot_site);
      // where the shoulder will be at touchdown, and the Raibert foothold below it
      const double ph = std::fmod(phase + kPhaseOffset[i], 1.0);
      const double s = leg.mode == LegMode::Late ? 1.0 : clampd((ph - duty) / (1 - duty), 0.0, 1.0);
      const double t_left = (1 - s) * t_swing;
      // the neutral foothold: below the shoulder, shifted with the CoM's offset from the trunk
      // origin so that the feet surround the CoM
      Vector3d shoulder_now = p + R * leg.shoulder;
      shoulder_now.head<2>() += (com - p).head<2>();
      const Vector3d arm = shoulder_now - com;
      const Vector3d arm_td = rot_z(yaw_rate_cmd_ * t_left) * arm;
      Vector3d foothold = com + arm_td + v_des * t_left;
      Vector3d v_h = v;
      v_h.z() = 0;
      Vector3d v_dh = v_des;
      v_dh.z() = 0;
      Vector3d offset = v_h * (0.5 * t_stance) + P.raibert_gain * (v_h - v_dh);
      if (offset.norm() > P.max_step) offset *= P.max_step / offset.norm();
      foothold += offset;
      if (leg.mode == LegMode::Swing && s < 0.75) {  // then fixed: a still landing
        // the foothold's height and the highest ground on the way from the terrain (ray casts,
        // every scan_every steps), else from the fitted plane
        const bool scan = P.terrain_scan && (leg.scan_countdown-- <= 0 || (foothold - leg.target).head<2>().norm() > 0.03);
        if (scan) {
          leg.scan_countdown = P.scan_every;
          const double zp = ground_z(foothold.x(), foothold.y());
          leg.target_ground = terrain_height(m, d, foothold.x(), foothold.y(), zp);
          double top = std::max(leg.liftoff.z() - foot_radius_, leg.target_ground);
          const int ns = 6;
          for (int k = 1; k < ns; ++k) {
            const double u = static_cast<double>(k) / ns;
            const double x = leg.liftoff.x() + u * (foothold.x() - leg.liftoff.x());
            const double y = leg.liftoff.y() + u * (foothold.y() - leg.liftoff.y());
            top = std::max(top, terrain_height(m, d, x, y, ground_z(x, y)));
          }
          leg.path_top = top;
        } else if (!P.terrain_scan) {
          leg.target_ground = ground_z(foothold.x(), foothold.y());
          leg.path_top = std::max(leg.liftoff.z() - foot_radius_, leg.target_ground);
        }
        foothold.z() = leg.target_ground + foot_radius_;
        leg.target = foothold;
      }
      Vector3d p_sw, v_sw;
      if (leg.mode == LegMode::Swing) {
        // over the first 1 - set_down of the swing: a cycloid in xy to the foothold while z rises
        // to swing_height above the highest ground on the way and comes down to the foothold
        // (smoothsteps); then straight down through the expected ground at a steady speed, so
        // that the foot lands moving down, not along the ground
        const double sd = P.set_down;
        const double sh = std::min(1.0, s / (1 - sd)), dsh = s < 1 - sd ? 1 / ((1 - sd) * t_swing) : 0.0;
        const double c = cycloid(sh), cd = cycloid_d(sh) * dsh;
        const Vector3d delta = leg.target - leg.liftoff;
        p_sw = leg.liftoff + c * delta;
        v_sw = cd * delta;
        const double z_peak = std::max(leg.path_top + foot_radius_, leg.liftoff.z()) + P.swing_height;
        const double z0 = leg.liftoff.z(), z1 = leg.target.z();
        const double u = sh < 0.5 ? sh / 0.5 : (sh - 0.5) / 0.5;
        const double sm = u * u * (3 - 2 * u), smd = 6 * u * (1 - u) * dsh / 0.5;
        p_sw.z() = sh < 0.5 ? z0 + (z_peak - z0) * sm : z_peak + (z1 - z_peak) * sm;
        v_sw.z() = sh < 0.5 ? (z_peak - z0) * smd : (z1 - z_peak) * smd;
        if (s > 1 - sd) {
          const double v_down = P.touchdown_depth / (sd * t_swing);
          p_sw.z() -= v_down * (s - (1 - sd)) * t_swing;
          v_sw.z() = -v_down;
        }
      } else {  // late: keep reaching down below the planned foothold
        p_sw = leg.target;
        p_sw.z() -= std::min(0.6 * leg.late_time + 0.01, 0.15);
        v_sw = Vector3d(0, 0, -0.6);
      }
      // joint targets by inverse kinematics, joint velocities through the leg Jacobian
      const Vector3d hip(d->xpos + 3 * leg.hip_body);
      const Vector3d q_des = leg_ik(leg, R.transpose() * (p_sw - hip));
      state_.swing_error[i] = (p_sw - Vector3d(d->site_xpos + 3 * leg.foot_site)).norm();
      Vector3d v_frozen = Vector3d::Zero();  // foot velocity with the leg joints held
      for (int row = 0; row < 3; ++row) {
        double acc_v = 0;
        for (int k = 0; k < m->nv; ++k) acc_v += jac_[row * m->nv + k] * qvel[k];
        v_frozen[row] = acc_v;
      }
      v_frozen -= J * qd;
      const Vector3d qd_des = (J.transpose() * J + 1e-4 * Matrix3d::Identity()).ldlt().solve(J.transpose() * (v_sw - v_frozen));
      torque = P.kp_swing * (q_des - q) + P.kd_swing * (qd_des - qd);
      for (int k = 0; k < 3; ++k) torque[k] += d->qfrc_bias[leg.dadr[k]];
      (void)p_foot;
    }
    for (int k = 0; k < 3; ++k) {
      const int a = leg.act[k];
      const double gain = m->actuator_gainprm[a * mjNGAIN];
      const double* bias = m->actuator_biasprm + a * mjNBIAS;
      double u = (torque[k] - bias[0] - bias[1] * q[k] - bias[2] * qd[k]) / (gain != 0 ? gain : 1.0);
      if (m->actuator_ctrllimited[a]) u = clampd(u, m->actuator_ctrlrange[2 * a], m->actuator_ctrlrange[2 * a + 1]);
      d->ctrl[a] = u;
    }
  }

  // --- report ---------------------------------------------------------------------------------
  for (int i = 0; i < 4; ++i) {
    state_.stance[i] = legs_[i].mode == LegMode::Stance;
    state_.contact[i] = legs_[i].contact;
    state_.force[i] = legs_[i].force;
  }
  state_.ground_normal = n_ground;
  state_.ground_height = z_ground;
  state_.v_des = v_des;
  state_.yaw_rate_des = yaw_rate_cmd_;
  state_.walking = walking;
}

std::unique_ptr<Controller> make_quadruped_controller(const RobotSpec&, const mjModel*) {
  return std::make_unique<QuadrupedController>();
}

}  // namespace trg::physics
