#pragma once
/// Orientation search of eq. 21: make a grasp executable by turning the gripper about its grasp
/// (closing) axis, which keeps the contacts where they are.
///
/// For a candidate with orientation R0 the samples are R_i = R0 Ry(theta_i), theta_i = 2 pi i / N,
/// and (optionally) the flipped gripper R0 Ry(theta_i) Rz(pi) (fingers swapped, same approach).
/// cost_i = (1 - |q(R0) . q(R_i)|) + C [IK infeasible] + C [gripper collides]. The deviation is at
/// most 1 < C, so the minimum-cost sample is the feasible one of least deviation: samples are
/// visited in that order and the search stops at the first feasible one (unless `exhaustive`).
/// Collision is checked first (cheap); IK only for collision-free samples. Candidates are tried in
/// order of decreasing quality; negative-quality ones are skipped.
///
/// Approach depth: a gripper that collides at an orientation (fingertips in the table under a
/// flat part, or in a neighbouring part) is drawn back along its approach axis in steps of
/// `backoff_step`, keeping the orientation and so the contacts' line, until it is free or its
/// fingertips would no longer reach `min_tip_reach` past the contacts' line (the pads would stop
/// covering the contacts): at most gripper.finger_tip - min_tip_reach. Backing off leaves the
/// eq. 21 cost unchanged, so each orientation is taken at its least collision-free backoff.
/// Backing off also keeps the pads on the part: of the object's extent along the approach between
/// the pads (CollisionScene::pad_span, clipped to what the unbacked pads reach), at least
/// `min_pad_cover` must stay covered by the pads, so a flat part on a table is not held by its top
/// edges with the last millimetres of the pads.
///
/// With `prefer_full_depth` (on), a candidate's orientations are first all searched at the grasp's
/// own depth, and backing off is tried only when none of them is feasible: a gripper drawn back
/// holds the part with the ends of its pads (a cup's rim pinched so turns in the pads and drops in a
/// shake), so another turn about the closing axis at full depth is preferred to a backed-off one
/// of less deviation.
///
/// Approach: a robot reaches the grasp along a straight line from a pre-grasp `approach_distance`
/// behind it (along -z). A sample is feasible only when the gripper's boxes swept over that line
/// are free too (a nearly horizontal approach that rises onto the grasp must not start in the
/// table; nothing may stand behind the palm).
///
/// Approach limits (the cell steering its grasps): a sample whose approach direction (the gripper's
/// +z, in the robot base frame) lies outside the cone `approach_cone_axis` / `approach_cone_angle`,
/// or comes from less than `min_approach_elevation` above the base's xy plane, is infeasible
/// without a collision or IK check (OrientationSample::outside_limits; the candidate's reason
/// counts them).
///
/// IK comes in as a callback, so this layer does not depend on the robot model; it is called from
/// the calling thread, one sample at a time. So does the optional arm check: called for a sample
/// whose gripper is free and whose IK succeeded, it says why the robot's arm cannot execute it
/// (its links against the cell or the path there), and such a sample is infeasible.

#include <graspxfer/core/grasp.hpp>
#include <graspxfer/core/types.hpp>
#include <graspxfer/grasping/collision.hpp>
#include <graspxfer/grasping/quality.hpp>

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace graspxfer {

/// Inverse kinematics: a joint solution for the TCP pose T_base_tcp, or nullopt when unreachable.
using IkFunction = std::function<std::optional<Eigen::VectorXd>(const Eigen::Isometry3d& T_base_tcp)>;

/// The arm at a sample: "" when the arm is free at the grasp and along its path, else why not
/// (which link, which waypoint). q is the IK solution, T_base_tcp the pose IK solved; the check
/// may replace q by another joint solution of the same pose (another IK branch) whose arm is free.
using ArmCheckFunction = std::function<std::string(Eigen::VectorXd& q, const Eigen::Isometry3d& T_base_tcp)>;

/// Parameters of the orientation search.
struct OrientationSearchOptions {
  int num_rotations = 36;             ///< N, samples over 360 deg about the grasp axis (the original included)
  bool include_flipped = true;        ///< also try the gripper turned by pi about its approach axis
  double infeasible_cost = 10.0;      ///< C of eq. 21; must exceed 1, the largest deviation
  bool skip_negative_quality = true;  ///< skip candidates whose quality is negative (rejected by the quality stage)
  int max_candidates = 0;             ///< search at most this many candidates (0 = all)
  bool exhaustive = false;            ///< evaluate every sample (IK and collision) of each searched candidate
  double backoff_step = 0.001;        ///< m, step of the approach-depth search on collision; 0 = never back off
  double min_tip_reach = 0.0;  ///< m, the fingertips must still reach this far past the grasp centre along the approach
  bool prefer_full_depth = true;  ///< search every orientation without backing off before any with it
  double min_pad_cover = 0.5;  ///< backing off keeps at least this fraction of the object's extent along the approach
                               ///< between the pads covered by the pads (0 = no such bound)
  double approach_distance = 0.05;  ///< m, the straight approach starts this far behind the grasp; the gripper swept
                                    ///< over it must be free (0 = the grasp pose alone)
  Eigen::Isometry3d T_grasp_tcp = Eigen::Isometry3d::Identity();  ///< the robot's TCP frame in the gripper frame
  /// Direction (robot base frame) the gripper should move along into the grasp, e.g. (0, 0, -1):
  /// straight down; (0, 0, 0) = no cone. With approach_cone_angle, an orientation whose approach
  /// (the gripper's +z) is farther than that angle from this axis is not used.
  Eigen::Vector3d approach_cone_axis = Eigen::Vector3d::Zero();
  double approach_cone_angle = M_PI;  ///< rad, half-angle of the approach cone, in (0, pi]; pi = any direction
  /// rad, in [-pi/2, pi/2]: the gripper must come from at least this far above the base's xy plane
  /// (the elevation, seen from the grasp, of the point the approach starts from: pi/2 straight from
  /// above, 0 horizontal); -pi/2 = no limit. Grasps from under the table plane are refused by 0.
  double min_approach_elevation = -M_PI / 2;
};

/// Why the search found nothing, or that it found something.
enum class OrientationSearchStatus {
  Ok,            ///< a feasible orientation of some candidate
  NoCandidates,  ///< no candidate to search (empty, all skipped)
  NoneFeasible,  ///< every searched candidate has no feasible orientation
};
/// "ok", "no_candidates" or "none_feasible".
const char* to_string(OrientationSearchStatus status);

/// One sampled orientation of a candidate.
struct OrientationSample {
  double angle = 0.0;    ///< rotation about the grasp axis, rad, in (-pi, pi]
  bool flipped = false;  ///< turned by pi about the approach axis
  Eigen::Isometry3d T_object_grasp =
      Eigen::Isometry3d::Identity();  ///< the gripper, backed off by `backoff` when evaluated
  double backoff = 0.0;               ///< m, how far the gripper was drawn back along its approach axis (-z)
  double deviation = 0.0;             ///< 1 - |q(R0) . q(R_i)|
  bool evaluated = false;             ///< false when the search stopped before this sample
  bool collides = false;  ///< gripper in collision (evaluated samples with a scene), at the grasp or on its approach
  bool approach_blocked = false;  ///< free at the grasp (after any backoff) but not on the straight approach to it
  bool outside_limits = false;  ///< its approach is outside approach_cone_axis / angle or below min_approach_elevation
                                ///< (not checked further)
  bool ik_tried = false;        ///< IK was called (collision-free samples, or all when exhaustive)
  bool ik_ok = false;           ///< IK found a solution
  bool arm_blocked = false;     ///< reachable, but the arm check failed (see CandidateReport::arm_reason)
  double cost = std::numeric_limits<double>::infinity();  ///< eq. 21; infinity when not evaluated
};

/// What the search did with one candidate.
struct CandidateReport {
  int index = -1;  ///< position in the input list
  double quality = 0.0;
  bool skipped = false;  ///< not searched (negative quality)
  bool feasible = false;
  int samples_evaluated = 0;
  int collisions = 0;           ///< evaluated samples in collision at every backoff tried, or on the approach
  int approach_collisions = 0;  ///< of those, free at the grasp but not on the approach
  int outside_limits = 0;       ///< evaluated samples whose approach is outside the approach limits
  int backed_off = 0;           ///< evaluated samples made collision-free by backing off
  int ik_failures = 0;          ///< samples where IK was tried and failed
  int arm_collisions = 0;       ///< reachable samples the arm check refused
  std::string arm_reason;       ///< the arm check's reason for the first of them
  int best_sample = -1;         ///< index into `samples` of the least-cost sample (-1 when none evaluated)
  std::string reason;           ///< why it was skipped or infeasible; empty when feasible
  std::vector<OrientationSample> samples;  ///< in the order visited (increasing deviation)
};

/// The outcome of the search.
struct OrientationSearchResult {
  OrientationSearchStatus status = OrientationSearchStatus::NoCandidates;
  std::string message;  ///< one line that says what happened
  int candidate = -1;   ///< input index of the chosen candidate
  Grasp grasp;          ///< the chosen candidate with its refined pose (T_object_grasp, the gripper as executed)
  Eigen::Isometry3d T_base_grasp = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();  ///< the pose handed to IK
  Eigen::VectorXd joints;                                        ///< the IK solution
  double angle = 0.0;                                            ///< rotation about the grasp axis, rad
  bool flipped = false;
  double backoff = 0.0;  ///< m, the chosen sample's draw-back along the approach axis
  double deviation = 0.0;
  double cost = std::numeric_limits<double>::infinity();
  int ik_calls = 0;
  std::vector<CandidateReport> candidates;  ///< in the order tried (by quality), skipped ones included
  double seconds = 0.0;
  bool ok() const { return status == OrientationSearchStatus::Ok; }
};

/// The sampled orientations of one grasp, in increasing deviation (not yet evaluated).
std::vector<OrientationSample> orientation_samples(const Grasp& grasp, const OrientationSearchOptions& options = {});

/// Eq. 21 over the candidates (qualities one per candidate, e.g. the isotropy), with the object at
/// T_base_object. `scene` (object frame) may be null: no collision check.
OrientationSearchResult search_orientations(const std::vector<Grasp>& candidates, const std::vector<double>& qualities,
                                            const Eigen::Isometry3d& T_base_object, const IkFunction& ik,
                                            const CollisionScene* scene = nullptr,
                                            const OrientationSearchOptions& options = {},
                                            const ArmCheckFunction& arm = {});

/// As above with the quality stage's results: ranked by isotropy, rejected ones skipped with their reason.
OrientationSearchResult search_orientations(const std::vector<Grasp>& candidates,
                                            const std::vector<GraspQuality>& qualities,
                                            const Eigen::Isometry3d& T_base_object, const IkFunction& ik,
                                            const CollisionScene* scene = nullptr,
                                            const OrientationSearchOptions& options = {},
                                            const ArmCheckFunction& arm = {});

}  // namespace graspxfer
