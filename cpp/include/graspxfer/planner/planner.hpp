#pragma once
/// The whole pipeline (docs/design.md data flow): scene -> segmentation -> recognition -> transfer ->
/// quality -> orientation search -> one executable grasp.
///
/// Frames: clouds handed to plan() / plan_scene() are in the camera frame; a template's warp maps
/// its object frame into the camera frame, so transferred grasps are T_camera_grasp. The robot sees
/// them through T_base_camera; IK targets T_base_flange = T_base_camera T_camera_grasp T_grasp_flange,
/// with T_grasp_flange = inverse(PlannerConfig::T_flange_grasp).
///
/// A Planner is immutable after construction: plan() and plan_scene() may be called concurrently
/// from several threads on one Planner (the templates, robot and config are shared read-only).

#include <graspxfer/grasping/collision.hpp>
#include <graspxfer/grasping/completion.hpp>
#include <graspxfer/grasping/orientation_search.hpp>
#include <graspxfer/grasping/pose_refinement.hpp>
#include <graspxfer/grasping/quality.hpp>
#include <graspxfer/grasping/sampling.hpp>
#include <graspxfer/grasping/transfer.hpp>
#include <graspxfer/perception/perception.hpp>
#include <graspxfer/planner/arm.hpp>
#include <graspxfer/recognition/recognition.hpp>
#include <graspxfer/recognition/templates.hpp>
#include <graspxfer/robot/kinematics.hpp>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace graspxfer {

/// How transferred grasps are ranked before the orientation search.
enum class RankBy {
  Isotropy,   ///< eq. 20, the paper's choice
  Epsilon,    ///< Ferrari-Canny L1
  Antipodal,  ///< how far inside the friction cones the contact normals lie
};
/// "isotropy", "epsilon" or "antipodal".
const char* to_string(RankBy rank);

/// What plan() does with an object no template explains (RecognitionResult::known false).
enum class UnknownObjects {
  Sample,  ///< plan grasps sampled on the object's own cloud (sampling.hpp); the default
  Skip,    ///< no grasp (PlanStatus::UnknownCategory), the paper's behaviour
};

/// "sample" or "skip".
const char* to_string(UnknownObjects mode);

/// Where a plan's grasps came from.
enum class GraspSource {
  None,         ///< no grasp was planned (the plan stopped before the grasps)
  Transferred,  ///< a template's taught grasps carried by the warp
  Sampled,      ///< sampled on the object cloud alone (sampling.hpp): unknown object, or sample_on_failure
};

/// "none", "transferred" or "sampled".
const char* to_string(GraspSource source);

/// Every setting of the planner. Lengths in metres, angles in radians, times in seconds.
struct PlannerConfig {
  perception::SegmentationConfig segmentation;  ///< plan_scene(): scene -> object clouds
  RecognitionOptions recognition;               ///< category by registration residual
  QualityOptions quality;                       ///< contacts, isotropy, epsilon, antipodal score
  GripperModel gripper;                         ///< parallel-jaw gripper geometry (collision, max opening)
  CollisionSceneOptions collision;              ///< octree resolution (the table plane is set per scene)
  /// The object model grasps are evaluated and collision-checked on: the observed cloud completed
  /// by the warped template (completion.hpp; on by default), or the observed cloud alone.
  CompletionOptions completion;
  /// Local search about each transferred pose for the most robust grasp on the object model
  /// (pose_refinement.hpp; off by default, see there), contacts kept on the taught grasp's parts.
  PoseRefinementOptions pose_refinement;
  OrientationSearchOptions orientation_search;  ///< eq. 21 orientation search (T_grasp_tcp is derived)
  /// The whole arm (arm.hpp): an orientation is executable only when the robot's links are free of
  /// the table, the keep-out boxes, the scene's other objects and each other at the grasp and along
  /// the approach and the lift; the plan carries that joint path (GraspPlan::trajectory).
  ArmOptions arm;
  /// Model-free grasps (sampling.hpp) for objects no template explains (unknown_objects) and, with
  /// sample_on_failure, for known objects whose transferred grasps all fail. finger_tip and
  /// finger_width are the gripper's.
  SamplingOptions sampling;
  /// An unknown object: sample grasps on its own cloud (sample, the default: the cell is not
  /// stuck, and no other category's grasp is executed on it) or give no grasp (skip).
  UnknownObjects unknown_objects = UnknownObjects::Sample;
  /// A known object whose transferred grasps (every template tried) give no executable grasp:
  /// also try grasps sampled on its cloud (on by default: a grasp without the taught intent, which
  /// the plan marks as source "sampled", is better for the cell than none; real parts of a taught
  /// category seen from one view often leave no taught grasp executable, a large clamp whose handle
  /// grasps the warp widened past the opening). false: no grasp then (the behaviour before).
  /// Untaught YCB objects, one view: executable 42 -> 48 of 56, held after the shake 22 -> 28
  /// (benchmarks/README.md, "Open set").
  bool sample_on_failure = true;
  /// plan_scene(): prefer an object with transferred grasps to one with sampled grasps when both
  /// are executable (true, the default), whatever their scores; false: the best score wins.
  bool prefer_known = true;
  IkOptions ik;  ///< IK solver settings
  /// The camera in the robot base frame.
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  /// The grasp centre (gripper frame) in the robot's tip frame (tool0 for the FANUC): gripper
  /// length along the tool z. Default: 0.15 m in front of the flange, axes aligned.
  Eigen::Isometry3d T_flange_grasp = Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 0.15));
  /// Joint configuration IK prefers (nearest solution); empty = zero clamped into the limits.
  Eigen::VectorXd ik_seed;
  /// Boxes in the robot base frame the gripper must stay out of, at the grasp and on its approach
  /// (fixtures, walls, a camera mount): an orientation whose gripper touches one is not used
  /// (collision hits Obstacle::KeepOut). At most 1000.
  std::vector<KeepOutBox> keep_out;
  /// Metric ordering the candidates. The antipodal score by default: it predicts which grasps
  /// hold in physics best of the three (graspxfer.sim, benchmarks/sim_metric_study.py: ROC AUC
  /// 0.731 against epsilon 0.676 and the paper's isotropy 0.643 on the demo grasps that reach the
  /// close; 0.683 / 0.427 / 0.350 against ACRONYM's own labels on its mug).
  RankBy rank_by = RankBy::Antipodal;
  /// Grasps whose warp Jacobian has s_max / s_min above this are distrusted (quality set negative).
  double max_distortion = 3.0;
  /// With a table plane: a grasp whose centre lies less than gripper.finger_tip above the table (its
  /// fingertips would reach it) and whose closing axis leaves the table plane by at most this angle
  /// is levelled: the closing axis is turned into the table plane about the grasp centre, and the
  /// levelled grasp replaces it when it passes the quality stage. A part lying flat has upright
  /// sides, a one-view registration tilts it by a few degrees, and a tilted gripper cannot reach
  /// down far enough to hold it. Rad; 0 = never.
  double level_near_table = 0.2618;
  /// plan(): the supporting plane (a, b, c, d) in the camera frame, (a, b, c) away from the table,
  /// used as a collision obstacle; plan_scene() uses the plane segmentation found instead.
  std::optional<Eigen::Vector4d> table_plane;
  /// plan_scene(): plan every object and take the best executable grasp (false: stop at the first).
  bool plan_all_objects = true;
  /// plan_scene(): objects are planned in order of accessibility (those no other object lies on
  /// first, highest first), and one another object lies on (more than max_covered of its points
  /// under another object's) is chosen only when no uncovered object has an executable grasp: in a
  /// pile, the arm takes what lies on top instead of pulling a part out from under others. Needs the
  /// support plane (segmentation's); false: segmentation order, the best grasp wherever it is.
  bool prefer_accessible = true;
  /// Fraction of an object's points that may lie under another object's (within 1 cm across the
  /// table, more than 1 cm higher) for it to count as uncovered (prefer_accessible).
  double max_covered = 0.05;
  /// plan_scene(): each object is planned from its own cut of the scene: segmented again from the
  /// raw points in a box about it (its extent grown by 6 cm or a quarter of its size, on a fixed 2 cm
  /// lattice), with that cut's support plane. Points added outside the box (another part 30 cm
  /// away) then leave its plan bit-identical. A cut whose object takes more than a tenth of its
  /// points from other objects of the scene's segmentation (two parts the scene kept apart) is not
  /// used: the scene's segmentation stands. False: the cloud and plane of the scene's segmentation.
  bool local_cut = true;
  /// plan_scene(): the gripper (at the grasp and on its approach) and the arm's links keep clear of
  /// the scene's other segmented objects (their points as octrees). False: each object is planned
  /// as if alone on the table (before issue 29).
  bool avoid_other_objects = true;
  /// When the recognised template's grasps give no executable grasp, also try up to this many
  /// runner-up templates whose unexplained score is within recognition.unknown_threshold (the
  /// object fits them too), best score first. 0 = only the recognised template.
  int template_fallbacks = 2;
  /// Objects with fewer points are not planned (PlanStatus::TooFewPoints): registration of a few
  /// dozen points says little, and such clusters are mostly fragments (a handle cut off its mug, a
  /// strip of table edge). 40 points is about 10 cm^2 of surface at the default 5 mm voxel.
  int min_object_points = 40;
  int num_threads = 0;  ///< threads for recognition and quality; 0 = all cores

  /// Reads a config from .json, .yaml or .yml; every field is optional (defaults above), unknown
  /// keys are errors. Throws ConfigError naming the file and the key.
  static PlannerConfig load(const std::string& path);
  /// Writes every field to .json, .yaml or .yml (atomically: write, then rename).
  void save(const std::string& path) const;
  /// The config as JSON text (every field).
  std::string to_json() const;
  /// Parses JSON text (as load()); `source` names it in errors.
  static PlannerConfig from_json(const std::string& text, const std::string& source = "<json>");
  /// Throws std::invalid_argument naming the first invalid field.
  void validate() const;
};

/// Why plan() produced no executable grasp (Ok when it did).
enum class PlanStatus {
  Ok,               ///< an executable grasp was chosen
  NoObject,         ///< plan_scene(): segmentation found no object
  TooFewPoints,     ///< the object cloud is too small to register
  UnknownCategory,  ///< no template is close enough (RecognitionResult::known is false)
  NoValidGrasp,     ///< every transferred grasp failed the quality stage
  NoFeasibleGrasp,  ///< no orientation of any valid grasp is reachable without collision
};
/// "ok", "no_object", "too_few_points", "unknown_category", "no_valid_grasp" or "no_feasible_grasp".
const char* to_string(PlanStatus status);

/// One transferred grasp with its evaluation (camera frame).
struct CandidateGrasp {
  TransferredGrasp transferred;  ///< pose T_camera_grasp as transferred by the warp, source grasp, distortion
  /// The refined grasp (T_camera_grasp) the later stages use: the transferred one moved by the
  /// local pose search (pose_refinement.hpp), or the transferred one when that is off or found nothing.
  Grasp grasp;
  PoseRefinement pose_refinement;  ///< the local search: offsets, robustness, the transferred pose's quality
  /// The orientation search found no refined pose executable and this one at its transferred pose
  /// (`grasp` is then the transferred grasp, `quality` its evaluation).
  bool used_transferred_pose = false;
  /// Rad the closing axis was turned into the table plane (PlannerConfig::level_near_table); 0 = not levelled.
  double levelled = 0.0;
  GraspQuality quality;      ///< of `grasp`: contacts, isotropy, epsilon, antipodal score, status
  double rank_score = -1.0;  ///< the metric of PlannerConfig::rank_by (-1 when rejected)
  std::string rejection;     ///< why it was rejected (quality or distortion); empty when valid
};

/// The outcome of planning one object.
struct GraspPlan {
  PlanStatus status = PlanStatus::NoObject;
  std::string message;               ///< one line saying what happened
  std::string category = "unknown";  ///< recognised category ("unknown" when none fits)
  RecognitionResult recognition;     ///< every template's score, the warp, timings
  /// Database index of the template whose grasps were planned: the recognised one, or the runner-up
  /// that gave the executable grasp (PlannerConfig::template_fallbacks); -1 when none was (unknown category).
  int template_index = -1;
  std::vector<CandidateGrasp> candidates;  ///< every transferred grasp of template_index
  /// The object model of template_index the grasps were evaluated on (observed + predicted points;
  /// empty when PlannerConfig::completion is off or the plan stopped before transfer).
  CompletedObject completion;
  OrientationSearchResult orientation_search;  ///< orientation search, per-candidate reasons
  /// Where the candidates came from: transferred from template_index, or sampled on the object
  /// (sampling.hpp; then candidates are the sampled grasps and completion is empty).
  GraspSource source = GraspSource::None;
  SupportModel sampled_model;  ///< the model sampled grasps were evaluated on (empty unless source is Sampled)
  int chosen = -1;             ///< index into candidates of the executed grasp (-1 when none)
  /// The candidates were refined by the local pose search because no transferred pose was
  /// executable (PoseRefinementOptions::fallback).
  bool refined_as_fallback = false;
  Grasp grasp;  ///< the chosen grasp after refinement, pose T_camera_grasp
  Eigen::Isometry3d T_camera_grasp = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_grasp = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();  ///< the pose IK solved
  Eigen::VectorXd joints;                                           ///< joint solution, rad (empty when none)
  /// The pick as a joint path (pre-grasp, approach, grasp, lift; arm.hpp), every sample checked
  /// with the arm's links when the robot has link geometry; empty when no grasp is executable.
  ArmTrajectory trajectory;
  /// True when the arm's links were checked (PlannerConfig::arm.enabled and the robot has link
  /// geometry); false: only the gripper was (the message says so).
  bool arm_checked = false;
  int object_points = 0;  ///< points of the object cloud
  /// Wall time per stage, in order: "segmentation" (plan_scene only), "recognition", "transfer",
  /// "completion", "quality" (pose refinement included), "refinement", "total".
  std::vector<std::pair<std::string, double>> timings;
  bool ok() const { return status == PlanStatus::Ok; }
  /// Seconds of a stage (0 when absent).
  double seconds(const std::string& stage) const;
};

/// The outcome of planning a whole scene.
struct ScenePlan {
  PlanStatus status = PlanStatus::NoObject;
  std::string message;
  perception::SegmentationResult segmentation;  ///< the objects found, with their clouds and indices
  std::vector<GraspPlan> objects;               ///< one per planned object, in planning order
  /// The segmentation object of each plan (index into segmentation.objects), same order as objects.
  std::vector<int> object_indices;
  /// Per plan, why it was not chosen ("" for the chosen one): its failure, the object lying under
  /// another, a sampled grasp where a transferred one was chosen, or a lower-ranked grasp.
  std::vector<std::string> skipped;
  /// Per segmentation object: the fraction of its points under another object's, and the height
  /// of its highest point above the support plane (m); empty without a plane.
  std::vector<double> covered, top_height;
  /// Per plan, the score plan_scene chooses by (the highest wins, the first planned on a tie):
  /// 100 for an object not lying under another (prefer_accessible), 10 for a transferred grasp
  /// (prefer_known), plus the chosen candidate's rank score; -inf for a plan with no executable
  /// grasp. A caller that rules some plans out (sim.clear_pile's retry) chooses among the rest by it.
  std::vector<double> choice_scores;
  int chosen_object = -1;                               ///< index into objects of the plan to execute (-1 when none)
  std::vector<std::pair<std::string, double>> timings;  ///< "segmentation", "planning", "total"
  bool ok() const { return status == PlanStatus::Ok; }
  /// The plan to execute; throws std::logic_error when there is none.
  const GraspPlan& chosen() const;
};

class Planner {
 public:
  /// Throws std::invalid_argument for an empty database or an invalid config.
  Planner(TemplateDatabase database, Robot robot, PlannerConfig config = {});
  /// Plans one object cloud (camera frame, metres). `normals` (same rows) are estimated when absent.
  /// `obstacles` (camera frame): the rest of the scene (other parts, clutter), which the arm's links
  /// must not touch (PlannerConfig::arm).
  GraspPlan plan(const CloudRef& object_cloud, const Cloud* normals = nullptr, const Cloud* obstacles = nullptr) const;
  /// Segments the scene (camera frame), plans its objects and chooses one grasp. `background` is an
  /// empty-workspace snapshot for background subtraction (else the table plane is removed);
  /// `colors` (one row per scene row) guide the segmentation's supervoxels.
  ScenePlan plan_scene(const CloudRef& scene_cloud, const Cloud* background = nullptr,
                       const Colors* colors = nullptr) const;
  const TemplateDatabase& database() const { return recognizer_.database(); }
  const Robot& robot() const { return robot_; }
  const PlannerConfig& config() const { return config_; }
  /// The templates prepared for config().recognition once, on construction (recognition.hpp).
  const Recognizer& recognizer() const { return recognizer_; }

 private:
  GraspPlan plan_object(const CloudRef& cloud, const Cloud* normals, const std::optional<Eigen::Vector4d>& plane,
                        const Cloud* obstacles) const;
  Robot robot_;
  PlannerConfig config_;
  std::optional<ArmModel> arm_model_;
  ArmObstacles arm_obstacles(const std::optional<Eigen::Vector4d>& plane, const Cloud* obstacles)
      const;               // the robot's links, when config_.arm.enabled and it has link geometry
  Recognizer recognizer_;  // holds the database
  /// Per template, per taught grasp: its contacts on the template itself (template frame), when
  /// the quality stage finds them; the pose refinement keeps transferred contacts near them.
  std::vector<std::vector<std::optional<ContactPair>>> taught_contacts_;
};

/// The plan as JSON (status, category, scores, candidates, chosen grasp in every frame, joints,
/// timings). Poses are 4x4 row lists.
std::string to_json(const GraspPlan& plan);
/// The scene plan as JSON (objects with their plans, the chosen one).
std::string to_json(const ScenePlan& plan);

}  // namespace graspxfer
