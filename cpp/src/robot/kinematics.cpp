#include "graspxfer/robot/kinematics.hpp"

#include "core/detail/timer.hpp"
#include "robot/enum_names.hpp"
#include "robot/fields.hpp"
#include "robot/robot_impl.hpp"

#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>

namespace graspxfer {

using namespace robot_detail;
using detail::Clock;
using detail::seconds_since;

// ------------------------------------------------------------------ Robot

const char* to_string(IkStatus status) { return enums::name_of(status, "?"); }

const char* to_string(IkMethod method) { return enums::name_of(method, "?"); }

Robot::Robot(std::shared_ptr<const Impl> impl) : impl_(std::move(impl)) {}

const char* to_string(LinkShape shape) { return enums::name_of(shape, "?"); }

const char* to_string(LinkSimplification simplification) { return enums::name_of(simplification, "?"); }

Robot Robot::from_urdf(const std::string& path, const std::string& base, const std::string& tip,
                       const LinkGeometryOptions& geometry) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw ConfigError("robot URDF '" + path + "': no such file");
  if (!S_ISREG(st.st_mode)) throw ConfigError("robot URDF '" + path + "': not a regular file");
  if (static_cast<std::uint64_t>(st.st_size) > kMaxUrdfBytes)
    throw ConfigError("robot URDF '" + path + "': larger than 8 MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError("robot URDF '" + path + "': cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ConfigError("robot URDF '" + path + "': cannot read the file");
  const auto slash = path.rfind('/');
  const std::string dir = slash == std::string::npos ? std::string(".") : path.substr(0, slash + (slash == 0));
  return Robot(build_chain(text.str(), "'" + path + "'", base, tip, geometry, file_mesh_loader(dir, geometry)));
}

Robot Robot::from_urdf_string(const std::string& xml, const std::string& base, const std::string& tip,
                              const LinkGeometryOptions& geometry) {
  return Robot(build_chain(xml, "<string>", base, tip, geometry,
                           file_mesh_loader(geometry.base_dir.empty() ? "." : geometry.base_dir, geometry)));
}

Robot Robot::fanuc_lr_mate_200id_7l() {
  // Parsed once, the meshes read from the library's embedded copies; copies share the chain.
  static const Robot robot(build_chain(fanuc_lr_mate_200id_7l_urdf(), "<built-in fanuc_lrmate200id7l>", "base_link",
                                       "tool0", LinkGeometryOptions{}, embedded_mesh_loader("")));
  return robot;
}

const std::string& Robot::fanuc_lr_mate_200id_7l_urdf() { return detail::fanuc_lrmate200id7l_urdf(); }

int Robot::dof() const { return impl_->dof; }
const std::string& Robot::name() const { return impl_->name; }
const std::string& Robot::base_link() const { return impl_->base; }
const std::string& Robot::tip_link() const { return impl_->tip; }
const std::vector<std::string>& Robot::joint_names() const { return impl_->joint_names; }
const Eigen::VectorXd& Robot::lower_limits() const { return impl_->lower; }
const Eigen::VectorXd& Robot::upper_limits() const { return impl_->upper; }
bool Robot::has_analytic_ik() const { return impl_->analytic; }
const std::vector<std::string>& Robot::link_names() const { return impl_->link_names; }
const std::vector<int>& Robot::link_bodies() const { return impl_->link_bodies; }
const std::vector<LinkGeometry>& Robot::link_geometry() const { return impl_->geometry; }
const std::vector<std::string>& Robot::geometry_warnings() const { return impl_->geometry_warnings; }
const std::vector<std::pair<std::string, std::string>>& Robot::disabled_collisions() const {
  return impl_->disabled_collisions;
}

void Robot::set_T_tip_tcp(const Eigen::Isometry3d& T_tip_tcp) {
  check_pose(T_tip_tcp.matrix(), "T_tip_tcp");
  T_tip_tcp_ = T_tip_tcp;
}

namespace {

void check_q(const Robot::Impl& m, const Eigen::VectorXd& q, const char* name) {
  if (q.size() != m.dof) {
    std::ostringstream msg;
    msg << name << ": expected " << m.dof << " joint values, got " << q.size();
    throw std::invalid_argument(msg.str());
  }
  for (int i = 0; i < m.dof; ++i)
    if (!std::isfinite(q(i))) {
      std::ostringstream msg;
      msg << name << ": value " << i << " (" << m.joint_names[static_cast<std::size_t>(i)] << ") is not finite ("
          << q(i) << ")";
      throw std::invalid_argument(msg.str());
    }
}

}  // namespace

Eigen::Isometry3d Robot::fk(const Eigen::VectorXd& q) const {
  check_q(*impl_, q, "q");
  Kinematics kin(*impl_, T_tip_tcp_);
  return kin.tcp(q);
}

std::vector<Eigen::Isometry3d> Robot::link_frames(const Eigen::VectorXd& q) const {
  check_q(*impl_, q, "q");
  // A copy of the chain per call: KDL joints cache their last pose (see Kinematics).
  const KDL::Chain chain = impl_->chain;
  std::vector<Eigen::Isometry3d> out;
  out.reserve(chain.getNrOfSegments() + 1);
  out.push_back(Eigen::Isometry3d::Identity());
  KDL::Frame F = KDL::Frame::Identity();
  for (unsigned s = 0, j = 0; s < chain.getNrOfSegments(); ++s) {
    const KDL::Segment& seg = chain.getSegment(s);
    const bool moves = seg.getJoint().getType() != KDL::Joint::Fixed;
    F = F * seg.pose(moves ? q(static_cast<Eigen::Index>(j)) : 0.0);
    j += moves;
    out.push_back(to_eigen(F));
  }
  return out;
}

bool Robot::within_limits(const Eigen::VectorXd& q, double tol) const {
  if (q.size() != impl_->dof) {
    std::ostringstream msg;
    msg << "q: expected " << impl_->dof << " joint values, got " << q.size();
    throw std::invalid_argument(msg.str());
  }
  for (int i = 0; i < impl_->dof; ++i)
    if (!(q(i) >= impl_->lower(i) - tol && q(i) <= impl_->upper(i) + tol)) return false;
  return true;
}

std::optional<Eigen::VectorXd> Robot::ik(const Eigen::Isometry3d& T_base_tcp,
                                         const std::optional<Eigen::VectorXd>& seed, const IkOptions& options) const {
  IkResult res = solve_ik(T_base_tcp, seed, options);
  if (!res.ok()) return std::nullopt;
  return std::move(res.q);
}

std::vector<Eigen::VectorXd> Robot::ik_solutions(const Eigen::Isometry3d& T_base_tcp,
                                                 const std::optional<Eigen::VectorXd>& seed,
                                                 const IkOptions& options) const {
  IkResult first = solve_ik(T_base_tcp, seed, options);  // validates the arguments
  std::vector<Eigen::VectorXd> out;
  if (!first.ok()) return out;
  out.push_back(first.q);
  const Impl& m = *impl_;
  if (!(m.analytic && first.method == IkMethod::Analytic)) return out;
  const Eigen::VectorXd s = seed ? *seed : default_seed(m);
  const Tolerances tol{options.position_tolerance, options.orientation_tolerance};
  Kinematics kin(m, T_tip_tcp_);
  bool degenerate = false;
  std::vector<std::pair<double, Eigen::VectorXd>> valid;
  for (Eigen::VectorXd q : closed_form(m, T_base_tcp * T_tip_tcp_.inverse(), s, degenerate))
    if (wrap_into_limits(m, q, s)) valid.emplace_back((q - s).squaredNorm(), q);
  std::sort(valid.begin(), valid.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& cand : valid) {
    Eigen::VectorXd q = cand.second;
    Vector6d e;
    int iterations = 0;
    if (!local_solve(kin, T_base_tcp, q, 10, tol, iterations, e) || !wrap_into_limits(m, q, s)) continue;
    const Vector6d err = pose_error(kin.tcp(q), T_base_tcp);
    if (!(err.head<3>().norm() <= options.position_tolerance && err.tail<3>().norm() <= options.orientation_tolerance))
      continue;
    const bool distinct =
        std::none_of(out.begin(), out.end(), [&](const Eigen::VectorXd& o) { return (o - q).norm() <= 1e-6; });
    if (distinct) out.push_back(q);
  }
  return out;
}

namespace {

// The IK options' ranges, and whether the robot has the method asked for.
void check_ik_options(const Robot::Impl& m, const IkOptions& options) {
  fields::check_fields(options, "options.");
  if (options.method == IkMethod::Analytic && !m.analytic)
    throw std::invalid_argument(
        "options.method: Analytic needs a 6R chain with joints 2 and 3 parallel and a "
        "spherical wrist; use Auto or Dls for '" +
        m.name + "'");
}

// KDL's Newton-Raphson with joint limits (IkMethod::KdlNr) from the seed s (clamped into the
// limits): q is KDL's answer; true when it reaches the pose within the tolerances.
bool kdl_nr(const Robot::Impl& m, Kinematics& kin, const Eigen::Isometry3d& T_base_tcp,
            const Eigen::Isometry3d& T_base_tip, const Eigen::VectorXd& s, const Tolerances& tol, int max_iterations,
            Eigen::VectorXd& q) {
  KDL::JntArray qmin(m.dof), qmax(m.dof), qinit(m.dof), qout(m.dof);
  qmin.data = m.lower;
  qmax.data = m.upper;
  qinit.data = s;
  clamp_to_limits(m, qinit.data);
  const KDL::Chain& chain = kin.chain();
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv vik(chain);
  // KDL compares each twist component with eps; the norm test below is the one that counts.
  const double eps = std::min(tol.position, tol.orientation) / std::sqrt(3.0);
  KDL::ChainIkSolverPos_NR_JL solver(chain, qmin, qmax, fk, vik, static_cast<unsigned>(max_iterations), eps);
  solver.CartToJnt(qinit, to_kdl(T_base_tip), qout);
  q = qout.data;
  return within(pose_error(kin.tcp(q), T_base_tcp), tol);
}

}  // namespace

IkResult Robot::solve_ik(const Eigen::Isometry3d& T_base_tcp, const std::optional<Eigen::VectorXd>& seed,
                         const IkOptions& options) const {
  const auto t0 = Clock::now();
  const Impl& m = *impl_;
  check_pose(T_base_tcp.matrix(), "T_base_tcp");
  if (seed) check_q(m, *seed, "seed");
  check_ik_options(m, options);

  const Eigen::VectorXd s = seed ? *seed : default_seed(m);
  const Tolerances tol{options.position_tolerance, options.orientation_tolerance};
  const Eigen::Isometry3d T_base_tip = T_base_tcp * T_tip_tcp_.inverse();
  const auto deadline =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.timeout));
  Kinematics kin(m, T_tip_tcp_);

  IkResult res;
  res.q = s;
  auto finish = [&](IkStatus status, const Eigen::VectorXd& q) {
    res.status = status;
    res.q = q;
    const Vector6d e = pose_error(kin.tcp(q), T_base_tcp);
    res.position_error = e.head<3>().norm();
    res.orientation_error = e.tail<3>().norm();
    // Every answer is checked by forward kinematics: "solved" reaches the pose within the tolerances.
    if (status == IkStatus::Solved &&
        !(res.position_error <= options.position_tolerance && res.orientation_error <= options.orientation_tolerance))
      res.status = IkStatus::NotConverged;
    res.seconds = seconds_since(t0);
    return res;
  };

  bool degenerate = false;
  Eigen::VectorXd start = s;  // where the numeric solvers begin
  if (m.analytic && (options.method == IkMethod::Auto || options.method == IkMethod::Analytic)) {
    res.method = IkMethod::Analytic;
    const std::vector<Eigen::VectorXd> branches = closed_form(m, T_base_tip, s, degenerate);
    std::vector<std::pair<double, Eigen::VectorXd>> valid;
    for (Eigen::VectorXd q : branches)
      if (wrap_into_limits(m, q, s)) valid.emplace_back((q - s).squaredNorm(), q);
    std::sort(valid.begin(), valid.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (std::size_t i = 0; i < valid.size(); ++i) {
      bool distinct = true;
      for (std::size_t j = 0; j < i && distinct; ++j) distinct = (valid[i].second - valid[j].second).norm() > 1e-6;
      res.solutions += distinct;
    }
    // The closed form is exact up to round-off and model rounding; a few Newton steps remove both.
    for (auto& cand : valid) {
      Eigen::VectorXd q = cand.second;
      Vector6d e;
      if (local_solve(kin, T_base_tcp, q, 10, tol, res.iterations, e) && wrap_into_limits(m, q, s))
        return finish(IkStatus::Solved, q);
    }
    // Clean geometry says no: that is final. Near a singularity or a reach boundary the closed form
    // may miss a solution, so Auto double-checks numerically.
    if ((!degenerate && valid.empty()) || options.method == IkMethod::Analytic) {
      res.solutions = 0;
      return finish(
          branches.empty() ? IkStatus::Unreachable : (valid.empty() ? IkStatus::JointLimits : IkStatus::NotConverged),
          s);
    }
    res.solutions = 0;
    if (!branches.empty()) start = branches.front();
  }

  if (options.method == IkMethod::KdlNr) {
    res.method = IkMethod::KdlNr;
    Eigen::VectorXd q;
    if (kdl_nr(m, kin, T_base_tcp, T_base_tip, s, tol, options.max_iterations, q) && within_limits(q, kLimitSlack)) {
      clamp_to_limits(m, q);
      return finish(IkStatus::Solved, q);
    }
    return finish(IkStatus::NotConverged, q);
  }

  // Damped least squares from the seed, then from random configurations until the budget is spent
  // (an attempt that has begun runs to its end: at most max_iterations steps).
  res.method = IkMethod::Dls;
  std::mt19937_64 rng(options.random_seed);
  Eigen::VectorXd q = start;
  clamp_to_limits(m, q);
  Eigen::VectorXd best = q;
  double best_cost = kInf;
  while (true) {
    Vector6d e;
    if (local_solve(kin, T_base_tcp, q, options.max_iterations, tol, res.iterations, e)) {
      // Prefer the 2 pi equivalent nearest the seed.
      Eigen::VectorXd wrapped = q;
      if (wrap_into_limits(m, wrapped, s)) q = wrapped;
      return finish(IkStatus::Solved, q);
    }
    const double cost = e.head<3>().squaredNorm() / (m.length_scale * m.length_scale) + e.tail<3>().squaredNorm();
    if (cost < best_cost) {
      best_cost = cost;
      best = q;
    }
    if (Clock::now() >= deadline) break;
    q = sample(m, rng);
    ++res.restarts;
  }
  return finish(IkStatus::NotConverged, best);
}

Eigen::VectorXd Robot::random_configuration(std::mt19937_64& rng) const { return sample(*impl_, rng); }

Eigen::VectorXd Robot::random_configuration(std::uint64_t seed) const {
  std::mt19937_64 rng(seed);
  return sample(*impl_, rng);
}

}  // namespace graspxfer
