// Gripper boxes against an FCL octree of the object cloud, and against a table half-space.
#include "graspxfer/grasping/collision.hpp"
#include "core/detail/parallel.hpp"
#include "grasping/enum_names.hpp"
#include "grasping/fields.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/octomap.h>
#include <omp.h>

#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace graspxfer {

const char* to_string(GripperPart part) { return enums::name_of(part); }

const char* to_string(Obstacle obstacle) { return enums::name_of(obstacle); }

void check_gripper(const GripperModel& g, const char* name) {
  fields::check_fields(g, std::string(name) + ".");
  // The grasp centre lies between the pads: the fingertips are beyond it, by at most the finger.
  if (!(g.finger_tip >= 0.0 && g.finger_tip <= g.finger_length)) {
    std::ostringstream msg;
    msg << name << ".finger_tip: must be in [0, finger_length] (the fingertips lie beyond the grasp centre, on the "
        << "finger) (got " << g.finger_tip << ")";
    throw std::invalid_argument(msg.str());
  }
}

namespace {
void check_width(double width) {
  if (!std::isfinite(width) || width < 0.0) {
    std::ostringstream msg;
    msg << "width: must be >= 0 and finite (got " << width << ")";
    throw std::invalid_argument(msg.str());
  }
}
}  // namespace

double GripperModel::opening(double width) const { return std::min(width + 2.0 * clearance, max_opening); }

std::vector<GripperBox> GripperModel::boxes(double width, double approach_sweep) const {
  if (!(approach_sweep >= 0.0) || !std::isfinite(approach_sweep)) {
    std::ostringstream msg;
    msg << "approach_sweep: must be >= 0 and finite (got " << approach_sweep << ")";
    throw std::invalid_argument(msg.str());
  }
  const double o = opening(width);
  const double finger_z = finger_tip - 0.5 * finger_length;
  std::vector<GripperBox> out(3);
  out[0].part = GripperPart::Palm;
  out[0].size = palm_size;
  out[0].T_grasp_box.translation() << 0.0, 0.0, finger_tip - finger_length - 0.5 * palm_size.z();
  for (int k = 0; k < 2; ++k) {
    GripperBox& f = out[static_cast<std::size_t>(k + 1)];
    const double side = k == 0 ? -1.0 : 1.0;
    f.part = k == 0 ? GripperPart::FingerNegative : GripperPart::FingerPositive;
    f.size << finger_width, finger_thickness, finger_length;
    f.T_grasp_box.translation() << 0.0, side * (0.5 * o + 0.5 * finger_thickness), finger_z;
  }
  // The boxes are axis-aligned in the gripper frame, so a box moved along z sweeps a longer box.
  for (GripperBox& b : out) {
    b.size.z() += approach_sweep;
    b.T_grasp_box.translation().z() -= 0.5 * approach_sweep;
  }
  return out;
}

struct CollisionScene::Impl {
  GripperModel gripper;
  CollisionSceneOptions options;
  std::shared_ptr<fcl::OcTreed> octree;
  std::unique_ptr<fcl::CollisionObjectd> object;
  std::unique_ptr<fcl::CollisionObjectd> scene;                  // the rest of the scene, when given
  Eigen::Matrix3Xd points;                                       // the object cloud, for pad_span
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> keep_out;  // options.keep_out as FCL boxes
  Eigen::Vector3d table_normal = Eigen::Vector3d::UnitZ();       // unit
  double table_offset = 0.0;                                     // n . x + offset = signed height above the table
  std::size_t voxels = 0;

  // Signed height of the lowest corner of a box above the table.
  double table_clearance(const Eigen::Isometry3d& T, const Eigen::Vector3d& size) const {
    const Eigen::Vector3d half = 0.5 * size;
    const Eigen::Vector3d local_n = T.linear().transpose() * table_normal;
    return table_normal.dot(T.translation()) + table_offset - half.cwiseProduct(local_n.cwiseAbs()).sum();
  }

  // Whether `box` touches `other`; when it does not and `distance` is asked, a gap smaller than
  // `nearest` becomes the nearest (`what`).
  static bool touches(const fcl::CollisionObjectd& box, const fcl::CollisionObjectd& other, bool distance,
                      const CollisionHit& what, double& nearest, CollisionResult& r) {
    fcl::CollisionRequestd request(1, false);
    fcl::CollisionResultd result;
    fcl::collide(&box, &other, request, result);
    if (result.isCollision()) return true;
    if (distance) {
      fcl::DistanceRequestd dreq;
      fcl::DistanceResultd dres;
      fcl::distance(&box, &other, dreq, dres);
      if (dres.min_distance >= 0.0 && dres.min_distance < nearest) {
        nearest = dres.min_distance;
        r.nearest = what;
      }
    }
    return false;
  }

  CollisionResult query(const Eigen::Isometry3d& T_object_grasp, double width, bool distance, bool first_only,
                        double approach_sweep = 0.0) const {
    const auto t0 = std::chrono::steady_clock::now();
    check_width(width);
    CollisionResult r;
    r.opening = gripper.opening(width);
    const auto boxes = gripper.boxes(width, approach_sweep);
    double nearest = std::numeric_limits<double>::infinity();
    for (const GripperBox& b : boxes) {
      const Eigen::Isometry3d T = T_object_grasp * b.T_grasp_box;
      const fcl::CollisionObjectd box(std::make_shared<fcl::Boxd>(b.size), T.linear(), T.translation());
      if (object && touches(box, *object, distance, CollisionHit{b.part, Obstacle::Object}, nearest, r)) {
        r.hits.push_back({b.part, Obstacle::Object});
        if (first_only) break;
      }
      if (scene && touches(box, *scene, distance, CollisionHit{b.part, Obstacle::Scene}, nearest, r)) {
        r.hits.push_back({b.part, Obstacle::Scene});
        if (first_only) break;
      }
      bool kept_out = false;
      for (const auto& k : keep_out)
        if (touches(box, *k, distance, CollisionHit{b.part, Obstacle::KeepOut}, nearest, r)) {
          kept_out = true;
          break;
        }
      if (kept_out) {
        r.hits.push_back({b.part, Obstacle::KeepOut});
        if (first_only) break;
      }
      if (options.table_plane) {
        const double h = table_clearance(T, b.size);
        if (h < 0.0) {
          r.hits.push_back({b.part, Obstacle::Table});
          if (first_only) break;
        } else if (distance && h < nearest) {
          nearest = h;
          r.nearest = CollisionHit{b.part, Obstacle::Table};
        }
      }
    }
    r.collides = !r.hits.empty();
    if (distance) {
      if (r.collides) {
        r.min_distance = 0.0;
        r.nearest = r.hits.front();
      } else {
        r.min_distance = nearest;
      }
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }
};

namespace {
// Every point marks its voxel of edge `resolution` occupied.
std::shared_ptr<fcl::OcTreed> octree_of(const CloudRef& cloud, double resolution, std::size_t* voxels) {
  auto tree = std::make_shared<octomap::OcTree>(resolution);
  for (Eigen::Index i = 0; i < cloud.rows(); ++i)
    tree->updateNode(octomap::point3d(static_cast<float>(cloud(i, 0)), static_cast<float>(cloud(i, 1)),
                                      static_cast<float>(cloud(i, 2))),
                     true, true);
  tree->updateInnerOccupancy();
  if (voxels) *voxels = tree->getNumLeafNodes();
  return std::make_shared<fcl::OcTreed>(std::shared_ptr<const octomap::OcTree>(tree));
}
}  // namespace

CollisionScene::CollisionScene(const CloudRef& object_cloud, const GripperModel& gripper,
                               const CollisionSceneOptions& options, const Cloud* scene_points) {
  check_cloud(object_cloud, "object_cloud", 0);
  if (scene_points) check_cloud(*scene_points, "scene_points", 0);
  check_gripper(gripper, "gripper");
  fields::check_fields(options, "options.");
  auto impl = std::make_shared<Impl>();
  impl->gripper = gripper;
  impl->options = options;
  if (options.table_plane) {
    const Eigen::Vector4d& p = *options.table_plane;
    const double len = p.head<3>().norm();
    if (!(len > 0.0)) throw std::invalid_argument("options.table_plane: needs a non-zero normal (a, b, c)");
    impl->table_normal = p.head<3>() / len;
    impl->table_offset = p(3) / len;
  }
  for (std::size_t i = 0; i < options.keep_out.size(); ++i) {
    const KeepOutBox& k = options.keep_out[i];
    const std::string where = "options.keep_out[" + std::to_string(i) + "]";
    check_rotation(k.rotation, (where + ".rotation").c_str());
    impl->keep_out.push_back(
        std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::Boxd>(k.extents), k.rotation, k.center));
  }
  impl->points = object_cloud.transpose();
  if (object_cloud.rows() > 0) {
    impl->octree = octree_of(object_cloud, options.resolution, &impl->voxels);
    impl->object =
        std::make_unique<fcl::CollisionObjectd>(impl->octree, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  }
  if (scene_points && scene_points->rows() > 0)
    impl->scene = std::make_unique<fcl::CollisionObjectd>(octree_of(*scene_points, options.resolution, nullptr),
                                                          Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
  impl_ = std::move(impl);
}

CollisionResult CollisionScene::check(const Eigen::Isometry3d& T_object_grasp, double width, bool compute_distance,
                                      double approach_sweep) const {
  check_pose(T_object_grasp.matrix(), "T_object_grasp");
  return impl_->query(T_object_grasp, width, compute_distance, false, approach_sweep);
}

std::vector<CollisionResult> CollisionScene::check(const PoseList& poses, const std::vector<double>& widths,
                                                   bool compute_distance) const {
  if (widths.size() != poses.size()) {
    std::ostringstream msg;
    msg << "widths: expected one per pose (" << poses.size() << "), got " << widths.size();
    throw std::invalid_argument(msg.str());
  }
  for (std::size_t i = 0; i < poses.size(); ++i) {
    check_pose(poses[i].matrix(), ("T_object_grasp[" + std::to_string(i) + "]").c_str());
    if (!std::isfinite(widths[i]) || widths[i] < 0.0)
      throw std::invalid_argument("widths[" + std::to_string(i) + "]: must be >= 0 and finite");
  }
  std::vector<CollisionResult> out(poses.size());
  const int threads = impl_->options.num_threads > 0 ? impl_->options.num_threads : omp_get_max_threads();
  const auto n = static_cast<std::ptrdiff_t>(poses.size());
  detail::parallel_for(
      n, threads,
      [&](std::ptrdiff_t i) {
        const auto k = static_cast<std::size_t>(i);
        out[k] = impl_->query(poses[k], widths[k], compute_distance, false);
      },
      /*chunk=*/8, /*min_n=*/16);
  return out;
}

bool CollisionScene::collides(const Eigen::Isometry3d& T_object_grasp, double width, double approach_sweep) const {
  check_pose(T_object_grasp.matrix(), "T_object_grasp");
  return impl_->query(T_object_grasp, width, false, true, approach_sweep).collides;
}

Eigen::Vector2d CollisionScene::pad_span(const Eigen::Isometry3d& T_object_grasp, double width) const {
  check_pose(T_object_grasp.matrix(), "T_object_grasp");
  check_width(width);
  const double hx = 0.5 * impl_->gripper.finger_width, hy = 0.5 * impl_->gripper.opening(width);
  const Eigen::Isometry3d T_grasp_object = T_object_grasp.inverse();
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::Vector2d span(inf, -inf);
  for (Eigen::Index i = 0; i < impl_->points.cols(); ++i) {
    const Eigen::Vector3d p = T_grasp_object * impl_->points.col(i);
    if (std::abs(p.x()) <= hx && std::abs(p.y()) <= hy) {
      span(0) = std::min(span(0), p.z());
      span(1) = std::max(span(1), p.z());
    }
  }
  if (!(span(0) <= span(1))) span.setConstant(std::numeric_limits<double>::quiet_NaN());
  return span;
}

const GripperModel& CollisionScene::gripper() const { return impl_->gripper; }
const CollisionSceneOptions& CollisionScene::options() const { return impl_->options; }
std::size_t CollisionScene::voxels() const { return impl_->voxels; }

}  // namespace graspxfer
