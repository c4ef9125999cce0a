#pragma once
/// The stages of Planner::plan for one object (planner.cpp reads as one call per stage):
///
///   recognise -> template_order -> per template: transfer, ObjectModel (completion, evaluator,
///   index, collision scene), score_candidates (pose refinement, levelling, quality, distortion),
///   search_orientations (eq. 21: reachability and collision) -> describe_transferred
///   or, for an unknown object (or sample_on_failure), plan_sampled on the object's own cloud.
///
/// and of Planner::plan_scene (scene.cpp): segment -> scene_order (accessibility) -> per object:
///   local_cut, other_objects, plan_object, choice_score until choice_is_final -> skip_reasons,
///   set_scene_status.
///
/// Private to the planner layer: the inputs every stage reads are gathered once in PlanContext.
#include "graspxfer/planner/planner.hpp"

#include "core/detail/point_search.hpp"

#include <optional>
#include <string>
#include <vector>

namespace graspxfer {
namespace detail {

/// What every stage of one plan() reads: the planner's settings and the object.
struct PlanContext {
  const PlannerConfig& config;
  const TemplateDatabase& database;
  /// Per template, per taught grasp: its contacts on the template (Planner::taught_contacts_).
  const std::vector<std::vector<std::optional<ContactPair>>>& taught_contacts;
  const CloudRef& cloud;                        ///< the observed object (camera frame)
  const Cloud& normals;                         ///< its normals
  const std::optional<Eigen::Vector4d>& plane;  ///< the table, when known
  IkFunction ik;                                ///< the robot's IK with the configured seed and options
  CollisionSceneOptions collision;              ///< config.collision with the table plane, one thread
  int threads = 1;                              ///< for the per-candidate loop
  const Robot& robot;                           ///< for the pick path
  const ArmScene* arm = nullptr;                ///< the arm's links in this cell; null: the arm is not checked
  /// The rest of the scene (camera frame: plan_scene's other objects, plan()'s obstacles), which the
  /// gripper must not touch either; null: none.
  const Cloud* obstacles = nullptr;
};

/// The orientation search's arm check: the pick path (arm_path) of a reachable sample, with the
/// links checked; empty when ctx.arm is null.
ArmCheckFunction arm_check(const PlanContext& ctx);

/// The IK function of `robot` with the config's seed and options.
IkFunction planner_ik(const Robot& robot, const PlannerConfig& config);

/// Seconds spent in the per-template stages, summed over templates and passes.
struct StageTimes {
  double transfer = 0.0, completion = 0.0, quality = 0.0, orientation_search = 0.0;
  void append_to(std::vector<std::pair<std::string, double>>& timings) const;
};

/// The templates whose grasps are tried, in order: the recognised one, then the runner-ups that
/// also fit by the warp (unexplained <= unknown_threshold), best ranking first, at most
/// `template_fallbacks` of them.
std::vector<int> template_order(const RecognitionResult& recognition, double unknown_threshold, int template_fallbacks);

/// What the quality and collision stages see of the object: a point set (the completed model, or
/// the observed cloud without completion) with its grasp evaluator, an optional point index and
/// the gripper's collision scene, built on first use. Keeps its own copy of the points.
class ObjectModel {
 public:
  ObjectModel(const CloudRef& points, const Cloud& normals, const QualityOptions& quality, bool with_index);
  const GraspEvaluator& evaluator() const { return evaluator_; }
  /// The index over the points (with_index), else nullptr.
  const KdTree* index() const { return index_ ? &*index_ : nullptr; }
  /// The gripper's collision scene of the points, with `obstacles` (the rest of the scene) when given.
  const CollisionScene& scene(const GripperModel& gripper, const CollisionSceneOptions& options,
                              const Cloud* obstacles = nullptr);

 private:
  Cloud points_;
  GraspEvaluator evaluator_;
  std::optional<KdTree> index_;
  std::optional<CollisionScene> scene_;
};

/// A refined grasp keeps its contacts on the taught grasp's parts of the template: the check for
/// transferred grasp `grasp` of template `template_index`, or nullptr where there is nothing to
/// check (no completion, part_radius 0, a grasp whose taught contacts were not found).
ContactCheck taught_part_check(const PlanContext& ctx, int template_index, const TransferredGrasp& grasp,
                               const CompletedObject& completion, const ObjectModel& model);

/// The candidates: every transferred grasp, refined by the local pose search when `refine`,
/// levelled near the table, evaluated and scored (rank_score -1 and a rejection when not valid).
/// Returns how many are valid.
int score_candidates(const PlanContext& ctx, int template_index, const std::vector<TransferredGrasp>& transferred,
                     bool refine, const CompletedObject& completion, const ObjectModel& model,
                     std::vector<CandidateGrasp>& candidates);

/// Why no candidate of `template_name` is valid, in words.
std::string no_valid_grasp_message(const std::vector<CandidateGrasp>& candidates, const std::string& template_name);

/// The orientation search (reachability, collision) over the plan's candidates (some valid); sets
/// plan.orientation_search. When no refined pose is executable and `try_transferred`, the transferred
/// poses are searched too (the local pose refinement never costs an executable grasp). Ok, or why
/// not in `why`.
PlanStatus search_orientations(const PlanContext& ctx, GraspPlan& plan, const CollisionScene& scene,
                               bool try_transferred, std::string& why);

/// Why an object is unknown, in words.
std::string unknown_reason(const RecognitionResult& recognition, double unknown_threshold);

/// The order in which plan_scene plans a scene's objects. Without a support plane: segmentation
/// order, nothing covered. With one: covered and top from accessibility(); with
/// config.prefer_accessible, objects covered by more than max_covered are `under` and come last,
/// the rest highest first (a stable sort).
struct SceneOrder {
  std::vector<int> order;
  std::vector<double> covered, top;
  std::vector<bool> under;
  bool is_covered(int k) const { return under[static_cast<std::size_t>(k)]; }
};
SceneOrder scene_order(const std::vector<perception::SegmentedObject>& objects,
                       const std::optional<Eigen::Vector4d>& plane, const PlannerConfig& config);

/// Every object's cloud but object k's, stacked: the obstacles of object k's plan.
Cloud other_objects(const std::vector<perception::SegmentedObject>& objects, int k);

/// How plan_scene chooses among executable plans: an uncovered object over a covered one, then a
/// transferred grasp over a sampled one (prefer_known), then the higher rank score.
double choice_score(const PlannerConfig& config, const GraspPlan& plan, bool covered);

/// True when no object planned later can beat the chosen one (so plan_scene stops planning, unless
/// plan_all_objects): an uncovered object with a transferred grasp (or any, without prefer_known).
bool choice_is_final(const PlannerConfig& config, const ScenePlan& scene, const SceneOrder& order);

/// Per plan of the scene, why it was not chosen ("" for the chosen one).
std::vector<std::string> skip_reasons(const PlannerConfig& config, const ScenePlan& scene, const SceneOrder& order);

/// The scene's status and message from its plans: Ok with the chosen object, NoObject, or the most
/// advanced failure of any object.
void set_scene_status(ScenePlan& scene);

/// How accessible each of a scene's objects is from above the support `plane` (a, b, c, d, unit
/// normal away from the table): covered[k] is the fraction of object k's points with a point of
/// another object above them (within `radius` across the plane and higher by more than
/// `clearance`), top[k] the height of its highest point above the plane.
struct Accessibility {
  std::vector<double> covered, top;
};
Accessibility accessibility(const std::vector<const Cloud*>& objects, const Eigen::Vector4d& plane, double radius,
                            double clearance);

/// An object segmented again from the raw scene points inside a box about it alone (local_cut.cpp).
struct LocalCut {
  perception::SegmentedObject object;    ///< its cloud, normals and scene rows in that cut
  std::optional<Eigen::Vector4d> plane;  ///< the cut's support plane, else the scene's
  int rounds = 0;                        ///< segmentations until the box stopped changing
};
/// The object's own cut (PlannerConfig::local_cut): the box is the object's extent grown by a margin
/// (6 cm, or a quarter of its largest extent) on a 2 cm lattice of the scene frame, re-derived from
/// each cut until it is unchanged (at most 4 rounds); the cut's object is the one sharing the most
/// scene rows with the object followed (at least half of them) and, given `owners` (the scene
/// segmentation's object per scene row, scene_owners), taking at most a tenth of its rows from
/// objects other than `self`; a cut that fails either keeps the previous round's. Nullopt when no
/// cut finds it (the scene's segmentation then stands).
std::optional<LocalCut> local_cut(const CloudRef& scene, const perception::SegmentedObject& object,
                                  const std::optional<Eigen::Vector4d>& scene_plane,
                                  const perception::SegmentationConfig& config, const Cloud* background,
                                  const Colors* colors, const std::vector<int>* owners = nullptr, int self = -1);
/// The object of `objects` each of `rows` scene rows belongs to (-1: none), for local_cut.
std::vector<int> scene_owners(Eigen::Index rows, const std::vector<perception::SegmentedObject>& objects);

/// The outcome of the transferred-grasp stages: Ok, or the first template's failure and why.
struct TransferOutcome {
  PlanStatus status = PlanStatus::NoValidGrasp;
  std::string message;
};

/// The transferred grasps of the templates in `order`, each: transfer through the warp, the object
/// model, score_candidates, search_orientations, until one is executable. Pass 0 plans the
/// transferred poses (refined when pose_refinement.enabled); only when no template gives an
/// executable grasp does pass 1 (pose_refinement.fallback) plan the refined poses, so that a plan
/// with an executable transferred grasp never changes. Fills the plan's candidates, completion,
/// orientation_search, template_index, source and the stage timings; on Ok the caller sets the chosen grasp.
TransferOutcome plan_transferred(const PlanContext& ctx, const std::vector<int>& order, GraspPlan& plan);

/// Sets the plan's chosen grasp, poses, joints and joint path from plan.orientation_search (which must be ok).
void set_chosen(const PlanContext& ctx, GraspPlan& plan);

/// The one-line message of a plan with an executable transferred grasp.
std::string describe_transferred(const PlanContext& ctx, const GraspPlan& plan);

/// The cell's collision options for one object: config.collision with the support `plane`, the
/// keep-out boxes moved from the base frame into the camera's, one thread.
CollisionSceneOptions cell_collision(const PlannerConfig& config, const std::optional<Eigen::Vector4d>& plane);

/// sample_on_failure, after every transferred grasp failed (`why`): grasps sampled on the object's
/// own cloud. True when one is executable: `plan` is then the sampled plan, its message naming the
/// transferred failure first. Else `why` gains why the sampled grasps failed too.
bool sample_after_transfer(const PlanContext& ctx, GraspPlan& plan, std::string& why);

/// The model-free stage: samples grasps on the object's own cloud and searches them; fills the
/// plan's candidates, orientation_search and (when one is executable) chosen grasp, and plan.message.
/// True when executable.
bool plan_sampled(const PlanContext& ctx, GraspPlan& plan);

}  // namespace detail
}  // namespace graspxfer
