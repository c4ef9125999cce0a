#pragma once
/// The whole arm: its links (Robot::link_geometry, FCL) against the cell and itself, and the joint
/// path of a pick (pre-grasp -> grasp -> lift).
///
/// ArmModel holds the links' FCL geometry, built once per robot (meshes as OBBRSS bounding-volume
/// trees, primitives as shapes), the gripper's boxes at full opening attached to the tip, and the
/// pairs of bodies that may touch: neighbouring bodies (one joint apart), every pair already in
/// contact at the zero configuration (the mesh's own overlaps at the joints), the pairs the robot
/// description declares (Robot::disabled_collisions) and ArmOptions::allowed_collisions. ArmScene adds the obstacles of
/// one plan in the robot base frame: the table (the half-space below its plane), the keep-out boxes and scene points
/// (an octree: the other objects of a scene). The links rigid with the base (mounted on the table) are never checked
/// against the cell. Both are immutable and safe to query from many threads.
///
/// arm_path(): the straight approach from `approach_distance` behind the grasp and the straight
/// lift by `lift_height` along the base's +z, sampled every `path_step` with IK seeded from the
/// sample before (the same branch: no joint may move more than `max_joint_step` between samples,
/// which rules out a wrist flip), the TCP between neighbouring samples (joint-space interpolation)
/// at most `max_deviation` off the straight line (else the step is halved, up to 8 times), every
/// sample checked by ArmScene.

#include <graspxfer/core/types.hpp>
#include <graspxfer/grasping/collision.hpp>
#include <graspxfer/robot/kinematics.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace graspxfer {

/// Two links whose contact is not a collision (URDF link names, or "gripper").
struct LinkPair {
  std::string a;
  std::string b;
};

/// Settings of the arm check and the pick path (PlannerConfig::arm).
struct ArmOptions {
  /// Check the arm's links at the grasp and along the path when the robot has link geometry (the
  /// built-in FANUC has). A robot without any keeps the gripper-only check; the plan says so.
  bool enabled = true;
  bool self_collision = true;   ///< also links against links (and the gripper against the arm)
  double lift_height = 0.10;    ///< m, the lift after the grasp, along the base's +z; 0 = no lift
  double path_step = 0.01;      ///< m, Cartesian spacing of the path's IK samples
  double max_joint_step = 0.3;  ///< rad (m for prismatic joints), the most any joint moves between neighbouring samples
  double max_deviation = 0.005;       ///< m, the most the TCP may leave the straight line between neighbouring samples
  double obstacle_resolution = 0.01;  ///< m, voxel edge of the scene points the links are checked against
  /// Pairs of links that may touch, besides neighbouring bodies, those in contact at the zero
  /// configuration and those the URDF declares (<disable_collisions>), e.g. [{"a": "link_3",
  /// "b": "gripper"}]. At most 1000.
  std::vector<LinkPair> allowed_collisions;
};

/// Throws std::invalid_argument naming the field unless `options` is valid.
void check_arm_options(const ArmOptions& options, const char* name);

/// What an arm query found.
struct ArmCheck {
  bool collides = false;
  std::string link;      ///< the link in contact ("gripper" for the attached gripper)
  std::string obstacle;  ///< "table", "keep_out[i]", "scene" or another link's name (self-collision)
  /// "link_3 against the table", or "" when free.
  std::string describe() const;
};

/// The links' collision geometry of one robot and the pairs allowed to touch, built once.
class ArmModel {
 public:
  /// Throws std::invalid_argument when an allowed pair names a link the robot does not have.
  ArmModel(const Robot& robot, const GripperModel& gripper, const Eigen::Isometry3d& T_tip_grasp,
           const ArmOptions& options = {});
  const Robot& robot() const;
  /// Links with geometry (the gripper last when attached).
  std::vector<std::string> links() const;
  /// The pairs never checked (neighbours, contact at zero, the allowed list), by link name.
  std::vector<LinkPair> allowed_pairs() const;
  /// True when the robot has link geometry.
  bool has_geometry() const;

  struct Impl;

 private:
  std::shared_ptr<const Impl> impl_;
  friend class ArmScene;
};

/// Obstacles of the cell, in the robot base frame.
struct ArmObstacles {
  std::optional<Eigen::Vector4d> table_plane;  ///< (a, b, c, d), (a, b, c) away from the table
  std::vector<KeepOutBox> keep_out;
  Cloud points;  ///< (N, 3) scene points (other objects)
};

/// An ArmModel in one cell.
class ArmScene {
 public:
  ArmScene(const ArmModel& model, const ArmObstacles& obstacles, const ArmOptions& options = {});
  /// The first contact of the arm at q (a configuration of the model's robot), or collides = false.
  ArmCheck check(const Eigen::VectorXd& q) const;
  const ArmModel& model() const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

/// The joint path of a pick.
struct ArmTrajectory {
  std::vector<std::string> joint_names;
  Eigen::MatrixXd positions;  ///< (K, dof) rad, pre-grasp first, then the approach, the grasp, the lift
  PoseList T_base_tcp;        ///< K TCP poses (the Cartesian waypoints the samples reach)
  int grasp_index = -1;       ///< the row of the grasp (pre-grasp is row 0, the lift's end the last)
  bool empty() const { return positions.rows() == 0; }
};

/// The outcome of arm_path().
struct ArmPathResult {
  bool ok = false;
  std::string reason;        ///< why not: "approach sample 3 of 5: link_4 against keep_out[0]", ...
  ArmTrajectory trajectory;  ///< when ok
};

/// The pick path for the TCP at `T_base_tcp` reached by `q_grasp`; `approach` is the gripper's
/// approach direction in the base frame (unit), `approach_distance` how far behind the grasp it
/// starts. `scene` null: reachability and continuity only. `held` (optional): the part being
/// picked (its points away from the gripper, see held_part_points), checked at the grasp and on
/// the approach but not on the lift, where it moves with the hand.
ArmPathResult arm_path(const Robot& robot, const ArmScene* scene, const Eigen::Isometry3d& T_base_tcp,
                       const Eigen::VectorXd& q_grasp, const Eigen::Vector3d& approach, double approach_distance,
                       const ArmOptions& options, const IkOptions& ik = {}, const ArmScene* held = nullptr);

/// The points of the part being picked that the arm's links must not touch: those farther from
/// the grasp centre than `clearance` (the gripper's own reach there: it is checked by the gripper's
/// collision scene). Same frame as `points`.
Cloud held_part_points(const CloudRef& points, const Eigen::Vector3d& grasp_centre, double clearance);

}  // namespace graspxfer
