#include "graspxfer/planner/planner.hpp"

#include "core/detail/timer.hpp"
#include "planner/enum_names.hpp"
#include "planner/stages.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace graspxfer {
namespace {

using detail::Clock;
const auto since = detail::seconds_since;

}  // namespace

const char* to_string(RankBy rank) { return enums::name_of(rank, "?"); }

const char* to_string(PlanStatus status) { return enums::name_of(status, "?"); }

const char* to_string(UnknownObjects mode) { return enums::name_of(mode, "?"); }

const char* to_string(GraspSource source) { return enums::name_of(source, "?"); }

namespace detail {
void check_config_values(const PlannerConfig& c);  // planner_config.cpp
}  // namespace detail

// plan() on an object cloud: beyond this it takes tens of seconds (a segmented object has 10^3-10^4).
constexpr Eigen::Index kMaxObjectPoints = 200000;

void PlannerConfig::validate() const {
  // Every range of the field lists, named by its dotted key, and the rules between fields.
  detail::check_config_values(*this);
  perception::check_config(segmentation, "segmentation.");
  check_gripper(gripper, "gripper");
  check_pose_refinement_options(pose_refinement, "pose_refinement");
}

double GraspPlan::seconds(const std::string& stage) const {
  for (const auto& [name, s] : timings)
    if (name == stage) return s;
  return 0.0;
}

const GraspPlan& ScenePlan::chosen() const {
  if (chosen_object < 0 || chosen_object >= static_cast<int>(objects.size()))
    throw std::logic_error("ScenePlan::chosen: no executable grasp in this scene (" + message + ")");
  return objects[static_cast<std::size_t>(chosen_object)];
}

namespace {

// The config the Planner runs with: validated, with the values several stages need set from one
// place. Throws std::invalid_argument.
PlannerConfig effective_config(const TemplateDatabase& database, const Robot& robot, PlannerConfig config) {
  if (database.empty()) throw std::invalid_argument("database: holds no template");
  config.validate();
  if (config.ik_seed.size() != 0 && config.ik_seed.size() != robot.dof())
    throw std::invalid_argument("ik_seed: has " + std::to_string(config.ik_seed.size()) + " entries, the robot has " +
                                std::to_string(robot.dof()) + " joints");
  config.quality.max_opening = config.gripper.max_opening;
  config.segmentation.T_base_camera = config.T_base_camera;
  config.quality.num_threads = config.num_threads;
  config.recognition.num_threads = config.num_threads;
  config.orientation_search.T_grasp_tcp = config.T_flange_grasp.inverse();
  config.sampling.finger_tip = config.gripper.finger_tip;
  config.sampling.finger_width = config.gripper.finger_width;
  return config;
}

}  // namespace

Planner::Planner(TemplateDatabase database, Robot robot, PlannerConfig config)
    : robot_(std::move(robot)),
      config_(effective_config(database, robot_, std::move(config))),
      recognizer_(std::move(database), config_.recognition) {
  if (config_.arm.enabled && robot_.has_link_geometry())
    arm_model_.emplace(robot_, config_.gripper, config_.T_flange_grasp, config_.arm);
  const TemplateDatabase& db = recognizer_.database();
  // The taught contacts, found once: the pose refinement keeps transferred contacts near them.
  taught_contacts_.resize(db.size());
  if (config_.completion.enabled && (config_.pose_refinement.enabled || config_.pose_refinement.fallback) &&
      config_.pose_refinement.part_radius > 0.0) {
    QualityOptions q = config_.quality;
    q.num_threads = 1;
    for (std::size_t k = 0; k < db.size(); ++k) {
      const Template& t = db.at(k);
      if (t.grasps.empty()) continue;
      const GraspEvaluator ev(t.cloud, t.normals, q);
      for (const Grasp& g : t.grasps) {
        const GraspQuality gq = ev.evaluate(g);
        taught_contacts_[k].push_back(gq.status == QualityStatus::NoContact ? std::nullopt
                                                                            : std::optional<ContactPair>(gq.contacts));
      }
    }
  }
}

GraspPlan Planner::plan(const CloudRef& object_cloud, const Cloud* normals, const Cloud* obstacles) const {
  if (obstacles) check_cloud(*obstacles, "obstacles", 0);
  check_cloud(object_cloud, "object_cloud", 0);
  if (normals && normals->rows() != object_cloud.rows())
    throw std::invalid_argument("normals: " + std::to_string(normals->rows()) + " rows for " +
                                std::to_string(object_cloud.rows()) + " points");
  if (normals) check_normals(*normals, "normals");
  if (object_cloud.rows() > kMaxObjectPoints)
    throw std::invalid_argument("object_cloud: " + std::to_string(object_cloud.rows()) +
                                " points; plan() takes at most " + std::to_string(kMaxObjectPoints) +
                                " (downsample first, e.g. a 2-5 mm voxel grid)");
  return plan_object(object_cloud, normals, config_.table_plane, obstacles);
}

// One named call per stage (planner/stages.hpp): recognise, then the transferred grasps of the
// recognised template and its runner-ups, or, for an object no template explains, grasps sampled
// on its own cloud.
GraspPlan Planner::plan_object(const CloudRef& cloud, const Cloud* normals_in,
                               const std::optional<Eigen::Vector4d>& plane, const Cloud* obstacles) const {
  const auto t_total = Clock::now();
  GraspPlan plan;
  plan.object_points = static_cast<int>(cloud.rows());
  auto finish = [&](PlanStatus status, std::string message) {
    plan.status = status;
    plan.message = std::move(message);
    if (status == PlanStatus::Ok && !plan.arm_checked)
      plan.message += config_.arm.enabled ? "; the arm's links were not checked (the robot has no link geometry)"
                                          : "; the arm's links were not checked (arm.enabled is false)";
    plan.timings.emplace_back("total", since(t_total));
    return plan;
  };
  if (cloud.rows() < config_.min_object_points)
    return finish(PlanStatus::TooFewPoints, "the object has " + std::to_string(cloud.rows()) + " points, at least " +
                                                std::to_string(config_.min_object_points) +
                                                " are needed (min_object_points)");
  const Cloud normals =
      normals_in ? *normals_in
                 : perception::estimate_normals(cloud, config_.segmentation.normal_radius, Eigen::Vector3d::Zero());
  std::optional<ArmScene> arm;
  if (arm_model_) arm.emplace(*arm_model_, arm_obstacles(plane, obstacles), config_.arm);
  const detail::PlanContext ctx{config_,
                                recognizer_.database(),
                                taught_contacts_,
                                cloud,
                                normals,
                                plane,
                                detail::planner_ik(robot_, config_),
                                detail::cell_collision(config_, plane),
                                config_.num_threads > 0 ? config_.num_threads : omp_get_max_threads(),
                                robot_,
                                arm ? &*arm : nullptr,
                                obstacles && obstacles->rows() > 0 ? obstacles : nullptr};

  const auto t = Clock::now();
  plan.recognition = recognizer_.recognize(cloud);
  plan.timings.emplace_back("recognition", since(t));
  plan.category = plan.recognition.category;
  if (!plan.recognition.known) {
    const std::string why = detail::unknown_reason(plan.recognition, config_.recognition.unknown_threshold);
    if (config_.unknown_objects == UnknownObjects::Skip) return finish(PlanStatus::UnknownCategory, why);
    if (detail::plan_sampled(ctx, plan)) return finish(PlanStatus::Ok, "unknown object (" + why + "): " + plan.message);
    return finish(PlanStatus::UnknownCategory, why + "; no sampled grasp was executable either (" + plan.message + ")");
  }

  const std::vector<int> order =
      detail::template_order(plan.recognition, config_.recognition.unknown_threshold, config_.template_fallbacks);
  detail::TransferOutcome transferred = detail::plan_transferred(ctx, order, plan);
  if (transferred.status == PlanStatus::Ok) {
    detail::set_chosen(ctx, plan);
    return finish(PlanStatus::Ok, detail::describe_transferred(ctx, plan));
  }
  if (config_.sample_on_failure && detail::sample_after_transfer(ctx, plan, transferred.message))
    return finish(PlanStatus::Ok, plan.message);
  return finish(transferred.status, transferred.message);
}

ArmObstacles Planner::arm_obstacles(const std::optional<Eigen::Vector4d>& plane, const Cloud* obstacles) const {
  // Camera frame -> base frame: n_b = R n_c, d_b = d_c - n_b . t.
  const Eigen::Isometry3d& T = config_.T_base_camera;
  ArmObstacles o;
  if (plane) {
    const Eigen::Vector3d n = T.linear() * plane->head<3>();
    o.table_plane = Eigen::Vector4d(n.x(), n.y(), n.z(), (*plane)(3) - n.dot(T.translation()));
  }
  o.keep_out = config_.keep_out;
  if (obstacles && obstacles->rows() > 0)
    o.points = ((obstacles->leftCols<3>() * T.linear().transpose()).rowwise() + T.translation().transpose());
  return o;
}

// One named call per stage (planner/stages.hpp): segment, order the objects by accessibility,
// plan each from its own cut with the rest of the scene as obstacles until the choice is final,
// then say why each plan not chosen was not.
ScenePlan Planner::plan_scene(const CloudRef& scene_cloud, const Cloud* background, const Colors* colors) const {
  const auto t_total = Clock::now();
  ScenePlan out;
  out.segmentation = perception::segment(scene_cloud, config_.segmentation, background, colors);
  const double t_seg = since(t_total);
  out.timings.emplace_back("segmentation", t_seg);
  std::optional<Eigen::Vector4d> plane = config_.table_plane;
  if (!out.segmentation.planes.empty()) plane = out.segmentation.planes.front();
  const auto t_plan = Clock::now();
  const auto& objects = out.segmentation.objects;
  const detail::SceneOrder order = detail::scene_order(objects, plane, config_);
  out.covered = order.covered;
  out.top_height = order.top;
  const std::vector<int> owners =
      config_.local_cut ? detail::scene_owners(scene_cloud.rows(), objects) : std::vector<int>();
  double best = -std::numeric_limits<double>::infinity();
  for (const int k : order.order) {
    const auto& obj = objects[static_cast<std::size_t>(k)];
    // The other objects are obstacles for the gripper and the arm.
    const Cloud others = config_.avoid_other_objects ? detail::other_objects(objects, k) : Cloud();
    const std::optional<detail::LocalCut> cut =
        config_.local_cut
            ? detail::local_cut(scene_cloud, obj, plane, config_.segmentation, background, colors, &owners, k)
            : std::nullopt;
    GraspPlan p = cut ? plan_object(cut->object.cloud, &cut->object.normals, cut->plane, &others)
                      : plan_object(obj.cloud, &obj.normals, plane, &others);
    p.timings.insert(p.timings.begin(), {"segmentation", t_seg});
    const double s =
        p.ok() ? detail::choice_score(config_, p, order.is_covered(k)) : -std::numeric_limits<double>::infinity();
    if (p.ok() && s > best) {
      best = s;
      out.chosen_object = static_cast<int>(out.objects.size());
    }
    out.choice_scores.push_back(s);
    out.objects.push_back(std::move(p));
    out.object_indices.push_back(k);
    if (detail::choice_is_final(config_, out, order)) break;
  }
  out.skipped = detail::skip_reasons(config_, out, order);
  out.timings.emplace_back("planning", since(t_plan));
  out.timings.emplace_back("total", since(t_total));
  detail::set_scene_status(out);
  return out;
}

}  // namespace graspxfer
