// The arm's links against the cell and themselves (FCL), and the pick path (what: arm.hpp).
#include "graspxfer/planner/arm.hpp"

#include "planner/fields.hpp"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/convex.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <octomap/octomap.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace graspxfer {

namespace {

using Geometry = std::shared_ptr<fcl::CollisionGeometryd>;

// One rigid piece of the arm: a link's collision element, or a box of the gripper.
struct Part {
  std::string name;  // link name ("gripper" for the gripper's boxes)
  int frame = 0;     // Robot::link_frames() index it moves with
  int body = 0;      // movable joints between the base and it
  Geometry geometry;
  // The part as a solid for the cell's obstacles: an FCL Convex when the mesh is convex (then an
  // obstacle entirely inside the link is found too; a triangle mesh only meets what crosses its
  // surface), else the same as `geometry`.
  Geometry solid;
  Eigen::Isometry3d T_frame_part = Eigen::Isometry3d::Identity();
  LinkShape shape = LinkShape::Box;
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Matrix3Xd vertices;  // a mesh's vertices (its lowest point over a plane, without FCL)

  // min over the part's points x (part frame) of m . x.
  double support_min(const Eigen::Vector3d& m) const {
    switch (shape) {
      case LinkShape::Mesh:
        return (m.transpose() * vertices).minCoeff();
      case LinkShape::Box:
        return -0.5 * (m.cwiseAbs().dot(size));
      case LinkShape::Sphere:
        return -size.x() * m.norm();
      case LinkShape::Capsule:
        return -0.5 * size.y() * std::abs(m.z()) - size.x() * m.norm();
      case LinkShape::Cylinder:
        return -0.5 * size.y() * std::abs(m.z()) - size.x() * m.head<2>().norm();
    }
    return 0.0;
  }
};

Part make_part(std::string name, int frame, int body, const LinkGeometry& g);

Geometry make_geometry(const LinkGeometry& g) {
  switch (g.shape) {
    case LinkShape::Box:
      return std::make_shared<fcl::Boxd>(g.size.x(), g.size.y(), g.size.z());
    case LinkShape::Cylinder:
      return std::make_shared<fcl::Cylinderd>(g.size.x(), g.size.y());
    case LinkShape::Sphere:
      return std::make_shared<fcl::Sphered>(g.size.x());
    case LinkShape::Capsule:
      return std::make_shared<fcl::Capsuled>(g.size.x(), g.size.y());
    case LinkShape::Mesh:
      break;
  }
  auto model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  std::vector<fcl::Vector3d> vertices(static_cast<std::size_t>(g.vertices.rows()));
  for (Eigen::Index i = 0; i < g.vertices.rows(); ++i)
    vertices[static_cast<std::size_t>(i)] = g.vertices.row(i).transpose();
  std::vector<fcl::Triangle> triangles(static_cast<std::size_t>(g.triangles.rows()));
  for (Eigen::Index i = 0; i < g.triangles.rows(); ++i)
    triangles[static_cast<std::size_t>(i)] =
        fcl::Triangle(static_cast<std::size_t>(g.triangles(i, 0)), static_cast<std::size_t>(g.triangles(i, 1)),
                      static_cast<std::size_t>(g.triangles(i, 2)));
  model->beginModel();
  model->addSubModel(vertices, triangles);
  model->endModel();
  model->computeLocalAABB();
  return model;
}

// Every vertex on one side of every triangle's plane (within round-off): a convex polytope.
bool is_convex(const LinkGeometry& g) {
  const Eigen::Index F = g.triangles.rows();
  // O(F V): beyond a few tens of millions of steps (meshes far finer than collision meshes) the
  // mesh is taken as it is, a triangle mesh.
  if (static_cast<double>(F) * static_cast<double>(g.vertices.rows()) > 5e7) return false;
  const Eigen::Matrix3Xd V = g.vertices.transpose();
  const double scale = std::max(1e-9, (g.vertices.colwise().maxCoeff() - g.vertices.colwise().minCoeff()).norm());
  for (Eigen::Index f = 0; f < F; ++f) {
    const Eigen::Vector3d a = V.col(g.triangles(f, 0)), b = V.col(g.triangles(f, 1)), c = V.col(g.triangles(f, 2));
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-12 * scale * scale) continue;
    n.normalize();
    const Eigen::VectorXd h = (n.transpose() * V).transpose().array() - n.dot(a);
    if (h.maxCoeff() > 1e-6 * scale && h.minCoeff() < -1e-6 * scale) return false;
  }
  return true;
}

Geometry make_convex(const LinkGeometry& g) {
  auto vertices = std::make_shared<std::vector<fcl::Vector3d>>();
  for (Eigen::Index i = 0; i < g.vertices.rows(); ++i) vertices->push_back(g.vertices.row(i).transpose());
  auto faces = std::make_shared<std::vector<int>>();
  for (Eigen::Index f = 0; f < g.triangles.rows(); ++f) {
    faces->push_back(3);
    for (int k = 0; k < 3; ++k) faces->push_back(g.triangles(f, k));
  }
  auto convex = std::make_shared<fcl::Convexd>(vertices, static_cast<int>(g.triangles.rows()), faces);
  convex->computeLocalAABB();
  return convex;
}

Part make_part(std::string name, int frame, int body, const LinkGeometry& g) {
  Part p;
  p.name = std::move(name);
  p.frame = frame;
  p.body = body;
  p.geometry = make_geometry(g);
  p.solid = g.shape == LinkShape::Mesh && is_convex(g) ? make_convex(g) : p.geometry;
  p.T_frame_part = g.T_link_geometry;
  p.shape = g.shape;
  p.size = g.size;
  if (g.shape == LinkShape::Mesh) p.vertices = g.vertices.transpose();
  return p;
}

bool collide(const fcl::CollisionGeometryd* a, const Eigen::Isometry3d& Ta, const fcl::CollisionGeometryd* b,
             const Eigen::Isometry3d& Tb) {
  fcl::CollisionRequestd request(1, false);
  fcl::CollisionResultd result;
  fcl::collide(a, fcl::Transform3d(Ta.matrix()), b, fcl::Transform3d(Tb.matrix()), request, result);
  return result.isCollision();
}

std::vector<Eigen::Isometry3d> part_poses(const std::vector<Part>& parts,
                                          const std::vector<Eigen::Isometry3d>& frames) {
  std::vector<Eigen::Isometry3d> out;
  out.reserve(parts.size());
  for (const Part& p : parts) out.push_back(frames[static_cast<std::size_t>(p.frame)] * p.T_frame_part);
  return out;
}

}  // namespace

void check_arm_options(const ArmOptions& o, const char* name) { fields::check_fields(o, std::string(name) + "."); }

std::string ArmCheck::describe() const {
  if (!collides) return "";
  return link + " against " +
         (obstacle == "table" || obstacle == "scene" || obstacle.rfind("keep_out", 0) == 0 ? "the " + obstacle
                                                                                           : obstacle);
}

// ------------------------------------------------------------------ ArmModel

struct ArmModel::Impl {
  Robot robot;
  std::vector<Part> parts;
  std::vector<std::pair<int, int>> self_pairs;  // part indices checked against each other
  std::vector<LinkPair> allowed;                // link pairs never checked, by name
  int base_body = 0;
  explicit Impl(Robot r) : robot(std::move(r)) {}
};

ArmModel::ArmModel(const Robot& robot, const GripperModel& gripper, const Eigen::Isometry3d& T_tip_grasp,
                   const ArmOptions& options) {
  check_arm_options(options, "options");
  check_gripper(gripper, "gripper");
  check_pose(T_tip_grasp.matrix(), "T_tip_grasp");
  auto impl = std::make_shared<Impl>(robot);
  const auto& bodies = robot.link_bodies();
  std::set<std::string> names;
  for (const LinkGeometry& g : robot.link_geometry()) {
    impl->parts.push_back(make_part(g.link, g.frame, bodies[static_cast<std::size_t>(g.frame)], g));
    names.insert(g.link);
  }
  if (!impl->parts.empty()) {
    // The gripper rides on the tip (the last frame), opened fully.
    const int tip = static_cast<int>(robot.link_names().size()) - 1;
    for (const GripperBox& b : gripper.boxes(gripper.max_opening)) {
      LinkGeometry g;
      g.shape = LinkShape::Box;
      g.size = b.size;
      g.T_link_geometry = T_tip_grasp * b.T_grasp_box;
      impl->parts.push_back(make_part("gripper", tip, bodies.back(), g));
    }
    names.insert("gripper");
  }
  for (const LinkPair& p : options.allowed_collisions)
    for (const std::string& l : {p.a, p.b})
      if (!names.count(l)) {
        std::string known;
        for (const auto& k : names) known += (known.empty() ? "" : ", ") + k;
        throw std::invalid_argument("allowed_collisions: no link '" + l + "' with geometry (links: " + known + ")");
      }
  auto allowed_by_list = [&](const std::string& a, const std::string& b) {
    const auto& declared = robot.disabled_collisions();
    return std::any_of(options.allowed_collisions.begin(), options.allowed_collisions.end(),
                       [&](const LinkPair& p) { return (p.a == a && p.b == b) || (p.a == b && p.b == a); }) ||
           std::any_of(declared.begin(), declared.end(), [&](const auto& p) {
             return (p.first == a && p.second == b) || (p.first == b && p.second == a);
           });
  };
  // Pairs in contact at the zero configuration are the meshes' own overlaps at the joints.
  const std::vector<Eigen::Isometry3d> T0 =
      part_poses(impl->parts, robot.link_frames(Eigen::VectorXd::Zero(robot.dof())));
  std::set<std::pair<std::string, std::string>> allowed;
  for (std::size_t i = 0; i < impl->parts.size(); ++i)
    for (std::size_t j = i + 1; j < impl->parts.size(); ++j) {
      const Part &a = impl->parts[i], &b = impl->parts[j];
      if (a.name == b.name) continue;
      const auto key = std::minmax(a.name, b.name);
      if (std::abs(a.body - b.body) <= 1 || allowed_by_list(a.name, b.name) ||
          collide(a.geometry.get(), T0[i], b.geometry.get(), T0[j])) {
        allowed.insert(key);
      }
    }
  for (std::size_t i = 0; i < impl->parts.size(); ++i)
    for (std::size_t j = i + 1; j < impl->parts.size(); ++j) {
      const Part &a = impl->parts[i], &b = impl->parts[j];
      if (a.name != b.name && !allowed.count(std::minmax(a.name, b.name)))
        impl->self_pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  for (const auto& [a, b] : allowed) impl->allowed.push_back({a, b});
  impl_ = std::move(impl);
}

const Robot& ArmModel::robot() const { return impl_->robot; }

std::vector<std::string> ArmModel::links() const {
  std::vector<std::string> out;
  for (const Part& p : impl_->parts)
    if (out.empty() || out.back() != p.name) out.push_back(p.name);
  return out;
}

std::vector<LinkPair> ArmModel::allowed_pairs() const { return impl_->allowed; }

bool ArmModel::has_geometry() const { return !impl_->parts.empty(); }

// ------------------------------------------------------------------ ArmScene

struct ArmScene::Impl {
  ArmModel model;
  bool self = true;
  std::optional<Eigen::Vector4d> table;  // unit normal, offset
  std::vector<std::shared_ptr<fcl::Boxd>> keep_out;
  std::vector<Eigen::Isometry3d> keep_out_pose;
  std::shared_ptr<fcl::OcTreed> octree;
  explicit Impl(const ArmModel& m) : model(m) {}
};

ArmScene::ArmScene(const ArmModel& model, const ArmObstacles& obstacles, const ArmOptions& options) {
  check_arm_options(options, "options");
  auto impl = std::make_shared<Impl>(model);
  impl->self = options.self_collision;
  if (obstacles.table_plane) {
    const Eigen::Vector4d& p = *obstacles.table_plane;
    const double n = p.head<3>().norm();
    if (!p.allFinite() || !(n > 0.0)) throw std::invalid_argument("table_plane: must be finite with a non-zero normal");
    // The table: n . x + d <= 0 (n unit). A part touches it when its lowest point along n does:
    // a support function over its vertices (FCL's mesh-halfspace test costs milliseconds).
    impl->table = p / n;
  }
  for (std::size_t i = 0; i < obstacles.keep_out.size(); ++i) {
    const KeepOutBox& k = obstacles.keep_out[i];
    if (!k.center.allFinite() || !k.extents.allFinite() || !(k.extents.minCoeff() > 0.0))
      throw std::invalid_argument("keep_out[" + std::to_string(i) + "]: needs a finite centre and positive extents");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = k.rotation;
    T.translation() = k.center;
    check_pose(T.matrix(), ("keep_out[" + std::to_string(i) + "]").c_str());
    impl->keep_out.push_back(std::make_shared<fcl::Boxd>(k.extents.x(), k.extents.y(), k.extents.z()));
    impl->keep_out_pose.push_back(T);
  }
  if (obstacles.points.rows() > 0) {
    check_cloud(obstacles.points, "obstacles.points", 1);
    auto tree = std::make_shared<octomap::OcTree>(options.obstacle_resolution);
    for (Eigen::Index i = 0; i < obstacles.points.rows(); ++i)
      tree->updateNode(
          octomap::point3d(static_cast<float>(obstacles.points(i, 0)), static_cast<float>(obstacles.points(i, 1)),
                           static_cast<float>(obstacles.points(i, 2))),
          true);
    impl->octree = std::make_shared<fcl::OcTreed>(tree);
  }
  impl_ = std::move(impl);
}

const ArmModel& ArmScene::model() const { return impl_->model; }

ArmCheck ArmScene::check(const Eigen::VectorXd& q) const {
  const ArmModel::Impl& m = *impl_->model.impl_;
  ArmCheck out;
  if (m.parts.empty()) return out;
  const std::vector<Eigen::Isometry3d> T = part_poses(m.parts, m.robot.link_frames(q));
  auto hit = [&](std::size_t i, std::string obstacle) {
    out.collides = true;
    out.link = m.parts[i].name;
    out.obstacle = std::move(obstacle);
    return out;
  };
  // The cell: every part but those rigid with the base (mounted on the table) and the gripper (its
  // own check, CollisionScene, covers it at the grasp and on the approach).
  for (std::size_t i = 0; i < m.parts.size(); ++i) {
    const Part& p = m.parts[i];
    if (p.body == m.base_body || p.name == "gripper") continue;
    if (impl_->table) {
      const Eigen::Vector3d n = impl_->table->head<3>();
      if (n.dot(T[i].translation()) + (*impl_->table)(3) + p.support_min(T[i].linear().transpose() * n) <= 0.0)
        return hit(i, "table");
    }
    for (std::size_t k = 0; k < impl_->keep_out.size(); ++k)
      if (collide(p.solid.get(), T[i], impl_->keep_out[k].get(), impl_->keep_out_pose[k]))
        return hit(i, "keep_out[" + std::to_string(k) + "]");
    if (impl_->octree && collide(p.solid.get(), T[i], impl_->octree.get(), Eigen::Isometry3d::Identity()))
      return hit(i, "scene");
  }
  if (impl_->self)
    for (const auto& [a, b] : m.self_pairs)
      if (collide(m.parts[static_cast<std::size_t>(a)].geometry.get(), T[static_cast<std::size_t>(a)],
                  m.parts[static_cast<std::size_t>(b)].geometry.get(), T[static_cast<std::size_t>(b)]))
        return hit(static_cast<std::size_t>(a), m.parts[static_cast<std::size_t>(b)].name);
  return out;
}

// ------------------------------------------------------------------ the pick path

namespace {

double distance_to_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

struct PathBuilder {
  const Robot& robot;
  const ArmScene* scene;
  const ArmScene* held;  // the part being picked: checked on the approach, not on the lift (it moves with the hand)
  const ArmOptions& o;
  const IkOptions& ik;
  std::vector<Eigen::VectorXd> q;
  PoseList T;
  std::string reason;

  // Appends the samples from the last one (q.back(), T.back()) to T_to along a straight line;
  // false (and the reason) when a sample is unreachable, jumps, deviates or collides.
  bool line(const Eigen::Isometry3d& T_to, const char* what) {
    const Eigen::Isometry3d T_from = T.back();
    const double length = (T_to.translation() - T_from.translation()).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(length / o.path_step - 1e-9)));
    for (int k = 1; k <= n; ++k) {
      Eigen::Isometry3d Tk = T_from;
      Tk.translation() =
          T_from.translation() + (T_to.translation() - T_from.translation()) * (static_cast<double>(k) / n);
      std::ostringstream where;
      where << what << " sample " << k << " of " << n;
      if (!step(Tk, where.str(), 0)) return false;
    }
    return true;
  }

  // One sample at Tk after the last; halves the step where the joint-space interpolation between
  // them leaves the line by more than max_deviation.
  bool step(const Eigen::Isometry3d& Tk, const std::string& where, int depth) {
    const Eigen::VectorXd& q_prev = q.back();
    const std::optional<Eigen::VectorXd> qk = robot.ik(Tk, q_prev, ik);
    if (!qk) {
      reason = where + ": unreachable (IK failed)";
      return false;
    }
    Eigen::Index joint = 0;
    const double jump = (*qk - q_prev).cwiseAbs().maxCoeff(&joint);
    const Eigen::Vector3d mid = robot.fk(0.5 * (*qk + q_prev)).translation();
    const double deviation = distance_to_segment(mid, T.back().translation(), Tk.translation());
    if (deviation > o.max_deviation || jump > o.max_joint_step) {
      if (depth < 8) {
        Eigen::Isometry3d Tm = Tk;
        Tm.translation() = 0.5 * (Tk.translation() + T.back().translation());
        return step(Tm, where, depth + 1) && step(Tk, where, depth + 1);
      }
      std::ostringstream msg;
      if (jump > o.max_joint_step)
        msg << where << ": " << robot.joint_names()[static_cast<std::size_t>(joint)] << " jumps " << jump
            << " rad (a branch change or a wrist flip; max_joint_step " << o.max_joint_step << ")";
      else
        msg << where << ": the TCP leaves the line by " << deviation * 1000.0 << " mm (max_deviation "
            << o.max_deviation * 1000.0 << " mm)";
      reason = msg.str();
      return false;
    }
    for (const ArmScene* s : {scene, held}) {
      if (!s) continue;
      const ArmCheck c = s->check(*qk);
      if (c.collides) {
        reason = where + ": " + c.describe();
        return false;
      }
    }
    q.push_back(*qk);
    T.push_back(Tk);
    return true;
  }
};

}  // namespace

ArmPathResult arm_path(const Robot& robot, const ArmScene* scene, const Eigen::Isometry3d& T_base_tcp,
                       const Eigen::VectorXd& q_grasp, const Eigen::Vector3d& approach, double approach_distance,
                       const ArmOptions& options, const IkOptions& ik, const ArmScene* held) {
  check_arm_options(options, "options");
  check_pose(T_base_tcp.matrix(), "T_base_tcp");
  if (!approach.allFinite() || std::abs(approach.norm() - 1.0) > 1e-6)
    throw std::invalid_argument("approach: must be a unit vector");
  if (!(approach_distance >= 0.0 && approach_distance <= 2.0))
    throw std::invalid_argument("approach_distance: must be in [0, 2] m");
  if (q_grasp.size() != robot.dof() || !q_grasp.allFinite())
    throw std::invalid_argument("q_grasp: expected " + std::to_string(robot.dof()) + " finite joint values");
  ArmPathResult res;
  for (const ArmScene* s : {scene, held}) {
    if (!s) continue;
    const ArmCheck c = s->check(q_grasp);
    if (c.collides) {
      res.reason = "at the grasp: " + c.describe();
      return res;
    }
  }
  // The approach, built backwards from the grasp (each sample seeded by the one nearer the grasp).
  PathBuilder back{robot, scene, held, options, ik, {q_grasp}, {T_base_tcp}, {}};
  if (approach_distance > 0.0) {
    Eigen::Isometry3d T_pre = T_base_tcp;
    T_pre.translation() -= approach_distance * approach;
    if (!back.line(T_pre, "approach")) {
      res.reason = back.reason;
      return res;
    }
  }
  PathBuilder lift{robot, scene, nullptr, options, ik, {q_grasp}, {T_base_tcp}, {}};
  if (options.lift_height > 0.0) {
    Eigen::Isometry3d T_lift = T_base_tcp;
    T_lift.translation().z() += options.lift_height;
    if (!lift.line(T_lift, "lift")) {
      res.reason = lift.reason;
      return res;
    }
  }
  ArmTrajectory& t = res.trajectory;
  t.joint_names = robot.joint_names();
  const std::size_t k = back.q.size() + lift.q.size() - 1;
  t.positions.resize(static_cast<Eigen::Index>(k), robot.dof());
  Eigen::Index r = 0;
  for (std::size_t i = back.q.size(); i-- > 0; ++r) {
    t.positions.row(r) = back.q[i].transpose();
    t.T_base_tcp.push_back(back.T[i]);
  }
  t.grasp_index = static_cast<int>(r - 1);
  for (std::size_t i = 1; i < lift.q.size(); ++i, ++r) {
    t.positions.row(r) = lift.q[i].transpose();
    t.T_base_tcp.push_back(lift.T[i]);
  }
  res.ok = true;
  return res;
}

Cloud held_part_points(const CloudRef& points, const Eigen::Vector3d& grasp_centre, double clearance) {
  std::vector<Eigen::Index> keep;
  const double c2 = clearance * clearance;
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if ((points.row(i).transpose() - grasp_centre).squaredNorm() > c2) keep.push_back(i);
  Cloud out(static_cast<Eigen::Index>(keep.size()), 3);
  for (std::size_t k = 0; k < keep.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = points.row(keep[k]);
  return out;
}

}  // namespace graspxfer
