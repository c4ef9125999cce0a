// The stages of Planner::plan for one object (what each does: stages.hpp).
#include "planner/stages.hpp"

#include "graspxfer/core/visibility.hpp"

#include "core/detail/parallel.hpp"
#include "core/detail/timer.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

namespace graspxfer {
namespace detail {
namespace {

const auto since = seconds_since;

/// The ranking metric of a candidate's quality.
double metric(const GraspQuality& q, RankBy rank) {
  if (!q.ok()) return -1.0;
  switch (rank) {
    case RankBy::Isotropy:
      return q.isotropy;
    case RankBy::Epsilon:
      return q.epsilon;
    case RankBy::Antipodal:
      return q.antipodal_score;
  }
  return -1.0;
}

}  // namespace

IkFunction planner_ik(const Robot& robot, const PlannerConfig& config) {
  const std::optional<Eigen::VectorXd> seed =
      config.ik_seed.size() ? std::optional<Eigen::VectorXd>(config.ik_seed) : std::nullopt;
  return [&robot, &config, seed](const Eigen::Isometry3d& T_base_flange) {
    return robot.ik(T_base_flange, seed, config.ik);
  };
}

namespace {

// The gripper's approach (its +z) in the base frame, for the flange pose IK solves.
Eigen::Vector3d approach_of(const PlanContext& ctx, const Eigen::Isometry3d& T_base_flange) {
  return (T_base_flange.linear() * ctx.config.T_flange_grasp.linear()).col(2).normalized();
}

// The part being picked as the arm's obstacle: its observed points farther from the grasp centre
// than the gripper reaches (the gripper's own check covers those nearer), one octree per grasp
// centre (5 mm cells: the orientations of one candidate share it).
class HeldPart {
 public:
  explicit HeldPart(const PlanContext& ctx) : ctx_(ctx) {
    const Eigen::Isometry3d& T = ctx.config.T_base_camera;
    points_ = (ctx.cloud * T.linear().transpose()).rowwise() + T.translation().transpose();
    for (const GripperBox& b : ctx.config.gripper.boxes(ctx.config.gripper.max_opening))
      reach_ = std::max(reach_, b.T_grasp_box.translation().norm() + 0.5 * b.size.norm());
  }
  const ArmScene* at(const Eigen::Isometry3d& T_base_flange) {
    const Eigen::Vector3d c = (T_base_flange * ctx_.config.T_flange_grasp).translation();
    const std::array<long, 3> key{std::lround(c.x() / 0.005), std::lround(c.y() / 0.005), std::lround(c.z() / 0.005)};
    auto it = scenes_.find(key);
    if (it == scenes_.end()) {
      ArmObstacles o;
      o.points = held_part_points(points_, c, reach_);
      it = scenes_.emplace(key, std::make_shared<const ArmScene>(ctx_.arm->model(), o, ctx_.config.arm)).first;
    }
    return it->second.get();
  }

 private:
  const PlanContext& ctx_;
  Cloud points_;
  double reach_ = 0.0;
  std::map<std::array<long, 3>, std::shared_ptr<const ArmScene>> scenes_;
};

ArmPathResult pick_path(const PlanContext& ctx, const Eigen::VectorXd& q, const Eigen::Isometry3d& T_base_flange,
                        HeldPart* held) {
  return arm_path(ctx.robot, ctx.arm, T_base_flange, q, approach_of(ctx, T_base_flange),
                  ctx.config.orientation_search.approach_distance, ctx.config.arm, ctx.config.ik,
                  held ? held->at(T_base_flange) : nullptr);
}

}  // namespace

ArmCheckFunction arm_check(const PlanContext& ctx) {
  if (!ctx.arm) return {};
  auto held = std::make_shared<HeldPart>(ctx);
  // The IK branch nearest the seed first; when its arm is blocked, the other branches of the same
  // pose (an elbow up instead of down, the wrist turned the other way) in order of nearness.
  return [&ctx, held](Eigen::VectorXd& q, const Eigen::Isometry3d& T_base_flange) {
    const ArmPathResult first = pick_path(ctx, q, T_base_flange, held.get());
    if (first.ok) return std::string();
    const std::optional<Eigen::VectorXd> seed =
        ctx.config.ik_seed.size() ? std::optional<Eigen::VectorXd>(ctx.config.ik_seed) : std::nullopt;
    for (const Eigen::VectorXd& other : ctx.robot.ik_solutions(T_base_flange, seed, ctx.config.ik)) {
      if ((other - q).norm() <= 1e-6) continue;
      if (pick_path(ctx, other, T_base_flange, held.get()).ok) {
        q = other;
        return std::string();
      }
    }
    return first.reason;
  };
}

void StageTimes::append_to(std::vector<std::pair<std::string, double>>& timings) const {
  timings.emplace_back("transfer", transfer);
  timings.emplace_back("completion", completion);
  timings.emplace_back("quality", quality);
  timings.emplace_back("refinement", orientation_search);  // the stage keeps its schema-2 name
}

std::vector<int> template_order(const RecognitionResult& recognition, double unknown_threshold,
                                int template_fallbacks) {
  std::vector<int> order{recognition.template_index};
  std::vector<int> rest;
  for (const auto& s : recognition.scores)
    if (s.template_index != recognition.template_index && s.rigidly_covered && s.unexplained <= unknown_threshold)
      rest.push_back(s.template_index);
  auto ranking = [&](int k) { return recognition.scores[static_cast<std::size_t>(k)].ranking; };
  std::stable_sort(rest.begin(), rest.end(), [&](int a, int b) { return ranking(a) < ranking(b); });
  for (int k : rest)
    if (static_cast<int>(order.size()) <= template_fallbacks) order.push_back(k);
  return order;
}

ObjectModel::ObjectModel(const CloudRef& points, const Cloud& normals, const QualityOptions& quality, bool with_index)
    : points_(points), evaluator_(points_, normals, quality) {
  if (with_index) index_.emplace(points_);
}

const CollisionScene& ObjectModel::scene(const GripperModel& gripper, const CollisionSceneOptions& options,
                                         const Cloud* obstacles) {
  if (!scene_) scene_.emplace(points_, gripper, options, obstacles);
  return *scene_;
}

ContactCheck taught_part_check(const PlanContext& ctx, int template_index, const TransferredGrasp& grasp,
                               const CompletedObject& completion, const ObjectModel& model) {
  const auto& taught = ctx.taught_contacts[static_cast<std::size_t>(template_index)];
  const double radius = ctx.config.pose_refinement.part_radius;
  const int src = grasp.source_index;
  if (!model.index() || !(radius > 0.0) || src < 0 || static_cast<std::size_t>(src) >= taught.size() ||
      !taught[static_cast<std::size_t>(src)])
    return nullptr;
  const ContactPair taught_pair = *taught[static_cast<std::size_t>(src)];
  const Cloud& template_cloud = ctx.database.at(static_cast<std::size_t>(template_index)).cloud;
  const KdTree& index = *model.index();
  return [&template_cloud, &index, &completion, radius, taught_pair](const GraspQuality& q) {
    for (int k = 0; k < 2; ++k) {
      const Eigen::Index row = index.nearest_index(q.contacts.row(k));
      const int tp = row >= 0 ? completion.template_point[row] : -1;
      if (tp < 0) continue;  // an observed point no template point explains: no part to compare
      if ((template_cloud.row(tp) - taught_pair.row(k)).norm() > radius) return false;
    }
    return true;
  };
}

int score_candidates(const PlanContext& ctx, int template_index, const std::vector<TransferredGrasp>& transferred,
                     bool refine, const CompletedObject& completion, const ObjectModel& model,
                     std::vector<CandidateGrasp>& candidates) {
  const PlannerConfig& config = ctx.config;
  const GraspEvaluator& evaluator = model.evaluator();
  const std::size_t n_grasps = transferred.size();
  std::vector<PoseRefinement> refined(n_grasps);
  const auto n_signed = static_cast<std::ptrdiff_t>(n_grasps);
  const int threads = ctx.threads;
  detail::parallel_for(n_signed, threads, [&](std::ptrdiff_t i) {
    const auto u = static_cast<std::size_t>(i);
    if (refine) {
      refined[u] = refine_grasp_pose(evaluator, transferred[u].grasp, config.pose_refinement,
                                     taught_part_check(ctx, template_index, transferred[u], completion, model));
    } else {
      refined[u].grasp = transferred[u].grasp;
      refined[u].quality = refined[u].transferred_quality = evaluator.evaluate(transferred[u].grasp);
      refined[u].evaluations = 1;
    }
  });
  // Grasps near the table with a slightly tilted closing axis: levelled (PlannerConfig::level_near_table).
  std::vector<double> levelled(n_grasps, 0.0);
  if (ctx.plane && config.level_near_table > 0.0) {
    for (std::size_t u = 0; u < n_grasps; ++u) {
      std::optional<LevelledGrasp> level =
          level_near_table(evaluator, refined[u].grasp, *ctx.plane, config.gripper.finger_tip, config.level_near_table);
      if (!level) continue;
      refined[u].grasp = level->grasp;
      refined[u].quality = std::move(level->quality);
      levelled[u] = level->tilt;
    }
  }
  candidates.clear();
  int valid = 0;
  for (std::size_t i = 0; i < n_grasps; ++i) {
    CandidateGrasp c;
    c.transferred = transferred[i];
    c.grasp = refined[i].grasp;
    c.quality = refined[i].quality;
    c.levelled = levelled[i];
    c.pose_refinement = std::move(refined[i]);
    c.rank_score = metric(c.quality, config.rank_by);
    if (!c.quality.ok()) {
      c.rejection = std::string(to_string(c.quality.status)) + ": " + c.quality.reason;
    } else if (!(transferred[i].distortion <= config.max_distortion)) {
      std::ostringstream msg;
      msg << "distortion: the warp stretches this region by " << transferred[i].distortion << " > "
          << config.max_distortion;
      c.rejection = msg.str();
      c.rank_score = -1.0;
    }
    if (c.rank_score >= 0.0) ++valid;
    candidates.push_back(std::move(c));
  }
  return valid;
}

std::string no_valid_grasp_message(const std::vector<CandidateGrasp>& candidates, const std::string& template_name) {
  return "none of the " + std::to_string(candidates.size()) + " transferred grasps of '" + template_name +
         "' passed the quality stage (first: " +
         (candidates.empty() ? std::string("the template has no taught grasp") : candidates.front().rejection) + ")";
}

PlanStatus search_orientations(const PlanContext& ctx, GraspPlan& plan, const CollisionScene& scene,
                               bool try_transferred, std::string& why) {
  const PlannerConfig& config = ctx.config;
  std::vector<Grasp> grasps;
  std::vector<double> scores;
  for (const auto& c : plan.candidates) {
    grasps.push_back(c.grasp);
    scores.push_back(c.rank_score);
  }
  plan.orientation_search = search_orientations(grasps, scores, config.T_base_camera, ctx.ik, &scene,
                                                config.orientation_search, arm_check(ctx));
  // The local pose refinement never costs an executable grasp: when no refined pose is
  // reachable without collision (a tilt or shift can bring a finger into the table or a
  // neighbouring part), the transferred poses are searched too.
  bool any_moved = false;
  for (const auto& c : plan.candidates) any_moved = any_moved || c.pose_refinement.moved;
  if (!plan.orientation_search.ok() && any_moved && try_transferred) {
    std::vector<Grasp> as_transferred;
    std::vector<double> transferred_scores;
    for (const auto& c : plan.candidates) {
      as_transferred.push_back(c.transferred.grasp);
      const GraspQuality& q0 = c.pose_refinement.transferred_quality;
      transferred_scores.push_back(c.transferred.distortion <= config.max_distortion ? metric(q0, config.rank_by)
                                                                                     : -1.0);
    }
    OrientationSearchResult r0 = search_orientations(as_transferred, transferred_scores, config.T_base_camera, ctx.ik,
                                                     &scene, config.orientation_search, arm_check(ctx));
    if (r0.ok()) {
      CandidateGrasp& c = plan.candidates[static_cast<std::size_t>(r0.candidate)];
      c.grasp = c.transferred.grasp;
      c.quality = c.pose_refinement.transferred_quality;
      c.rank_score = transferred_scores[static_cast<std::size_t>(r0.candidate)];
      c.rejection.clear();
      c.used_transferred_pose = true;
      plan.orientation_search = std::move(r0);
    }
  }
  if (plan.orientation_search.ok()) return PlanStatus::Ok;
  why = plan.orientation_search.message;
  return PlanStatus::NoFeasibleGrasp;
}

std::string unknown_reason(const RecognitionResult& recognition, double unknown_threshold) {
  if (!recognition.reason.empty()) return recognition.reason;
  std::ostringstream msg;
  msg << "no template explains it: nearest is '" << recognition.nearest_category << "' with unexplained score "
      << recognition.normalized_score << " > unknown_threshold " << unknown_threshold;
  return msg.str();
}

TransferOutcome plan_transferred(const PlanContext& ctx, const std::vector<int>& order, GraspPlan& plan) {
  const PlannerConfig& config = ctx.config;
  const PoseRefinementOptions& popt = config.pose_refinement;
  const bool complete = config.completion.enabled;
  StageTimes times;
  // Without completion the model is the observed cloud for every template: built once.
  std::optional<ObjectModel> observed;
  if (!complete) observed.emplace(ctx.cloud, ctx.normals, config.quality, false);
  TransferOutcome first;
  bool found = false;
  const int passes = !popt.enabled && popt.fallback ? 2 : 1;
  struct Unrefined {  // pass 0's report, kept when pass 1 finds nothing either
    std::vector<CandidateGrasp> candidates;
    OrientationSearchResult orientation_search;
    CompletedObject completion;
  };
  std::optional<Unrefined> unrefined;
  for (int pass = 0; pass < passes && !found; ++pass) {
    const bool refine = popt.enabled || pass == 1;
    for (std::size_t attempt = 0; attempt < order.size() && !found; ++attempt) {
      const int index = order[attempt];
      const Template& tmpl = ctx.database.at(static_cast<std::size_t>(index));
      const AlignResult& alignment = plan.recognition.scores[static_cast<std::size_t>(index)].alignment;
      plan.template_index = index;
      plan.candidates.clear();
      plan.orientation_search = OrientationSearchResult{};
      auto t = Clock::now();
      const std::vector<TransferredGrasp> transferred = transfer_grasps(tmpl.grasps, alignment.warp);
      times.transfer += since(t);
      // The object model: the observation completed by this template's warped shape.
      std::optional<ObjectModel> completed;
      if (complete) {
        t = Clock::now();
        plan.completion = complete_object(ctx.cloud, ctx.normals, tmpl, *alignment.warp, config.completion);
        completed.emplace(plan.completion.points, plan.completion.normals, config.quality, true);
        times.completion += since(t);
      }
      ObjectModel& model = complete ? *completed : *observed;
      t = Clock::now();
      const int valid = score_candidates(ctx, index, transferred, refine, plan.completion, model, plan.candidates);
      times.quality += since(t);
      std::string why;
      PlanStatus status = PlanStatus::NoValidGrasp;
      if (valid == 0) {
        why = no_valid_grasp_message(plan.candidates, tmpl.name);
      } else {
        t = Clock::now();
        status =
            search_orientations(ctx, plan, model.scene(config.gripper, ctx.collision, ctx.obstacles), pass == 0, why);
        times.orientation_search += since(t);
      }
      found = status == PlanStatus::Ok;
      plan.refined_as_fallback = found && pass == 1;
      if (!found && pass == 0 && attempt == 0) first = TransferOutcome{status, why};
    }
    if (!found && pass == 0 && passes == 2)
      unrefined = Unrefined{plan.candidates, plan.orientation_search, plan.completion};
  }
  times.append_to(plan.timings);
  plan.source = GraspSource::Transferred;
  if (found) return TransferOutcome{PlanStatus::Ok, ""};
  if (unrefined) {
    plan.candidates = std::move(unrefined->candidates);
    plan.orientation_search = std::move(unrefined->orientation_search);
    plan.completion = std::move(unrefined->completion);
  }
  if (order.size() > 1)
    first.message += "; " + std::to_string(order.size() - 1) + " runner-up template(s) gave none either";
  if (unrefined) first.message += "; the local pose refinement (pose_refinement.fallback) found none either";
  plan.template_index = order.front();
  return first;
}

void set_chosen(const PlanContext& ctx, GraspPlan& plan) {
  plan.chosen = plan.orientation_search.candidate;
  plan.grasp = plan.orientation_search.grasp;
  plan.T_camera_grasp = plan.orientation_search.grasp.pose;
  plan.T_base_grasp = plan.orientation_search.T_base_grasp;
  plan.T_base_flange = plan.orientation_search.T_base_tcp;
  plan.joints = plan.orientation_search.joints;
  plan.arm_checked = ctx.arm != nullptr;
  // With the arm checked the search already found this path; without, it is reachability only
  // and may fail (then the trajectory stays empty).
  std::optional<HeldPart> held;
  if (ctx.arm) held.emplace(ctx);
  ArmPathResult path = pick_path(ctx, plan.joints, plan.T_base_flange, held ? &*held : nullptr);
  if (path.ok) plan.trajectory = std::move(path.trajectory);
}

std::string describe_transferred(const PlanContext& ctx, const GraspPlan& plan) {
  std::ostringstream msg;
  const CandidateGrasp& cg = plan.candidates[static_cast<std::size_t>(plan.chosen)];
  msg << plan.category << ": grasp '" << plan.grasp.name << "' (" << to_string(ctx.config.rank_by) << " "
      << cg.rank_score << "), rotated " << plan.orientation_search.angle * 180.0 / M_PI << " deg about its axis"
      << (plan.orientation_search.flipped ? ", flipped" : "");
  if (plan.orientation_search.backoff > 0.0)
    msg << ", backed off " << plan.orientation_search.backoff * 1000.0 << " mm";
  const PoseRefinement& pr = cg.pose_refinement;
  if (cg.used_transferred_pose)
    msg << ", at its transferred pose (no refined pose was executable)";
  else if (pr.moved)
    msg << (plan.refined_as_fallback ? ", refined (no transferred pose was executable) by (" : ", refined by (")
        << pr.closing_shift * 1000.0 << ", " << pr.approach_shift * 1000.0 << ") mm, " << pr.rotation * 180.0 / M_PI
        << " deg about the approach, " << pr.tilt * 180.0 / M_PI << " deg tilt";
  if (plan.template_index != plan.recognition.template_index)
    msg << ", from runner-up template '" << ctx.database.at(static_cast<std::size_t>(plan.template_index)).name
        << "' (the best template's grasps were not executable)";
  return msg.str();
}

bool plan_sampled(const PlanContext& ctx, GraspPlan& plan) {
  const PlannerConfig& config = ctx.config;
  auto t = Clock::now();
  plan.source = GraspSource::Sampled;
  plan.template_index = -1;
  plan.candidates.clear();
  plan.completion = CompletedObject{};
  plan.orientation_search = OrientationSearchResult{};
  // Limbs are told from edges only in one camera's view: a cloud fused from all round was not seen
  // from the viewpoint.
  const Eigen::Vector3d& eye = config.completion.viewpoint;
  const std::optional<Eigen::Vector3d> camera =
      is_single_view(ctx.cloud, eye) ? std::optional<Eigen::Vector3d>(eye) : std::nullopt;
  plan.sampled_model = support_completion(ctx.cloud, ctx.normals, ctx.plane, config.sampling, camera);
  QualityOptions qopt = config.quality;
  qopt.num_threads = 1;
  const GraspEvaluator evaluator(plan.sampled_model.points, plan.sampled_model.normals, qopt);
  const SampledGrasps sampled =
      sample_grasps(plan.sampled_model, evaluator, ctx.plane, config.completion.viewpoint, config.sampling);
  plan.timings.emplace_back("sampling", since(t));
  if (sampled.grasps.empty()) {
    std::ostringstream m;
    m << "no antipodal grasp on the object's own cloud (" << sampled.seeds << " seeds, " << sampled.candidates
      << " with a far contact, " << sampled.valid << " valid)";
    plan.message = m.str();
    return false;
  }
  t = Clock::now();
  std::vector<double> scores;
  for (std::size_t i = 0; i < sampled.grasps.size(); ++i) {
    CandidateGrasp c;
    c.transferred.grasp = sampled.grasps[i];
    c.transferred.source_index = -1;
    c.transferred.distortion = 1.0;
    c.grasp = sampled.grasps[i];
    c.quality = sampled.qualities[i];
    c.pose_refinement.grasp = c.grasp;
    c.pose_refinement.quality = c.pose_refinement.transferred_quality = c.quality;
    c.pose_refinement.valid = true;
    c.rank_score = metric(c.quality, config.rank_by);
    // The search takes them best first by the sampler's ranking (which weighs the centre of mass).
    scores.push_back(std::max(1e-6, 1.0 + sampled.scores[i]));
    plan.candidates.push_back(std::move(c));
  }
  const CollisionScene scene(plan.sampled_model.points, config.gripper, ctx.collision, ctx.obstacles);
  std::vector<Grasp> grasps;
  for (const auto& c : plan.candidates) grasps.push_back(c.grasp);
  plan.orientation_search = search_orientations(grasps, scores, config.T_base_camera, ctx.ik, &scene,
                                                config.orientation_search, arm_check(ctx));
  plan.timings.emplace_back("refinement", since(t));
  if (!plan.orientation_search.ok()) {
    plan.message =
        std::to_string(sampled.grasps.size()) + " sampled grasps, none executable: " + plan.orientation_search.message;
    return false;
  }
  set_chosen(ctx, plan);
  std::ostringstream msg;
  const CandidateGrasp& c = plan.candidates[static_cast<std::size_t>(plan.chosen)];
  msg << "sampled grasp '" << plan.grasp.name << "' (" << to_string(config.rank_by) << " " << c.rank_score << ", of "
      << sampled.grasps.size() << " sampled), rotated " << plan.orientation_search.angle * 180.0 / M_PI
      << " deg about its axis" << (plan.orientation_search.flipped ? ", flipped" : "");
  if (plan.orientation_search.backoff > 0.0)
    msg << ", backed off " << plan.orientation_search.backoff * 1000.0 << " mm";
  plan.message = msg.str();
  return true;
}

CollisionSceneOptions cell_collision(const PlannerConfig& config, const std::optional<Eigen::Vector4d>& plane) {
  CollisionSceneOptions collision = config.collision;
  collision.table_plane = plane;
  // The cell's keep-out boxes (base frame) in the frame of the cloud (camera).
  const Eigen::Isometry3d T_camera_base = config.T_base_camera.inverse();
  collision.keep_out.clear();
  for (const KeepOutBox& k : config.keep_out) {
    KeepOutBox c = k;
    c.center = T_camera_base * k.center;
    c.rotation = T_camera_base.linear() * k.rotation;
    collision.keep_out.push_back(c);
  }
  collision.num_threads = 1;
  return collision;
}

bool sample_after_transfer(const PlanContext& ctx, GraspPlan& plan, std::string& why) {
  // The transferred plan's report is kept in the message; the sampled candidates replace it.
  GraspPlan sampled = plan;
  if (plan_sampled(ctx, sampled)) {
    plan = std::move(sampled);
    plan.message = plan.category + " (" + why + "): " + plan.message;
    return true;
  }
  why += "; no sampled grasp (sample_on_failure) was executable either (" + sampled.message + ")";
  return false;
}

}  // namespace detail
}  // namespace graspxfer
