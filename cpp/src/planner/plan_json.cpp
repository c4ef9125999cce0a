// The plan and scene plan as JSON (schema: docs/plan_json.md).
#include "graspxfer/planner/planner.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>

namespace graspxfer {

namespace {
using nlohmann::json;
json pose_json(const Eigen::Isometry3d& T) {
  json a = json::array();
  for (int r = 0; r < 4; ++r) a.push_back(json::array({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}));
  return a;
}
json recognition_json(const RecognitionResult& r) {
  json scores = json::array();
  for (const auto& s : r.scores)
    scores.push_back({{"template", s.name},
                      {"category", s.category},
                      {"dissimilarity", s.dissimilarity},
                      {"rigid_dissimilarity", s.rigid_dissimilarity},
                      {"score", s.score},
                      {"normalized_score", s.normalized_score},
                      {"shape_distance", s.shape_distance},
                      {"intrinsic_score", s.intrinsic_score},
                      {"ranking", s.ranking},
                      {"seconds", s.seconds},
                      {"aligned", s.aligned},
                      {"descriptor_distance", s.descriptor_distance},
                      {"object_coverage", s.object_coverage},
                      {"template_coverage", s.template_coverage},
                      {"rigid_object_coverage", s.rigid_object_coverage},
                      {"min_rigid_coverage", s.min_rigid_coverage},
                      {"rigidly_covered", s.rigidly_covered},
                      {"unexplained", std::isfinite(s.unexplained) ? json(s.unexplained) : json(nullptr)}});
  // One meaning per name: a template's normalized_score is its own; what "known" is decided on
  // (the lowest over all templates, the intrinsic score included) is the known_score.
  const double chosen_normalized = r.template_index >= 0 && static_cast<std::size_t>(r.template_index) < r.scores.size()
                                       ? r.scores[static_cast<std::size_t>(r.template_index)].normalized_score
                                       : std::numeric_limits<double>::quiet_NaN();
  return {{"known", r.known},
          {"category", r.category},
          {"nearest_category", r.nearest_category},
          {"template_index", r.template_index},
          {"template_normalized_score", std::isfinite(chosen_normalized) ? json(chosen_normalized) : json(nullptr)},
          {"known_score", r.normalized_score},
          {"reason", r.reason},
          {"scores", scores}};
}

json candidates_json(const std::vector<CandidateGrasp>& candidates) {
  json cands = json::array();
  for (const auto& c : candidates)
    cands.push_back(
        {{"name", c.transferred.grasp.name},
         {"T_camera_grasp", pose_json(c.grasp.pose)},
         {"T_camera_grasp_transferred", pose_json(c.transferred.grasp.pose)},
         {"pose_refinement",
          {{"moved", c.pose_refinement.moved},
           {"valid", c.pose_refinement.valid},
           {"closing_shift_m", c.pose_refinement.closing_shift},
           {"approach_shift_m", c.pose_refinement.approach_shift},
           {"rotation_rad", c.pose_refinement.rotation},
           {"tilt_rad", c.pose_refinement.tilt},
           {"robustness", c.pose_refinement.robustness},
           {"transferred_robustness", c.pose_refinement.transferred_robustness},
           {"transferred_quality_status", to_string(c.pose_refinement.transferred_quality.status)},
           {"used_transferred_pose", c.used_transferred_pose}}},
         {"levelled_rad", c.levelled},
         {"width_m", c.transferred.grasp.width},
         {"distortion", std::isfinite(c.transferred.distortion) ? json(c.transferred.distortion) : json(nullptr)},
         {"quality_status", to_string(c.quality.status)},
         {"isotropy", c.quality.isotropy},
         {"epsilon", c.quality.epsilon},
         {"antipodal_score", c.quality.antipodal_score},
         {"rank_score", c.rank_score},
         {"rejection", c.rejection}});
  return cands;
}

json chosen_json(const GraspPlan& p) {
  json joints = json::array();
  for (Eigen::Index i = 0; i < p.joints.size(); ++i) joints.push_back(p.joints[i]);
  return {{"index", p.chosen},
          {"name", p.grasp.name},
          {"source", to_string(p.source)},
          {"width_m", p.grasp.width},
          {"T_camera_grasp", pose_json(p.T_camera_grasp)},
          {"T_base_grasp", pose_json(p.T_base_grasp)},
          {"T_base_flange", pose_json(p.T_base_flange)},
          {"joints_rad", joints},
          {"rotation_about_axis_rad", p.orientation_search.angle},
          {"flipped", p.orientation_search.flipped},
          {"backoff_m", p.orientation_search.backoff},
          {"refined_as_fallback", p.refined_as_fallback}};
}

json trajectory_json(const ArmTrajectory& t) {
  json rows = json::array(), poses = json::array();
  for (Eigen::Index r = 0; r < t.positions.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < t.positions.cols(); ++c) row.push_back(t.positions(r, c));
    rows.push_back(std::move(row));
    poses.push_back(pose_json(t.T_base_tcp[static_cast<std::size_t>(r)]));
  }
  return {{"joint_names", t.joint_names},
          {"positions_rad", rows},
          {"T_base_flange", poses},
          {"grasp_index", t.grasp_index}};
}

json refinement_json(const OrientationSearchResult& r) {
  json reasons = json::array();
  for (const auto& c : r.candidates)
    reasons.push_back({{"index", c.index},
                       {"feasible", c.feasible},
                       {"collisions", c.collisions},
                       {"backed_off", c.backed_off},
                       {"ik_failures", c.ik_failures},
                       {"arm_collisions", c.arm_collisions},
                       {"arm_reason", c.arm_reason},
                       {"reason", c.reason}});
  return {{"status", to_string(r.status)}, {"message", r.message}, {"candidates", reasons}};
}

json plan_json(const GraspPlan& p) {
  json j;
  j["status"] = to_string(p.status);
  j["message"] = p.message;
  j["category"] = p.category;
  j["template_index"] = p.template_index;
  j["source"] = to_string(p.source);
  j["object_points"] = p.object_points;
  j["recognition"] = recognition_json(p.recognition);
  j["candidates"] = candidates_json(p.candidates);
  j["completion"] = {{"observed_points", p.completion.observed_count},
                     {"predicted_points", p.completion.predicted_count},
                     {"carved", p.completion.carved},
                     {"duplicates", p.completion.duplicates},
                     {"untrusted", p.completion.untrusted},
                     {"template_normals", p.completion.template_normals}};
  j["sampled_model"] = {{"observed_points", p.sampled_model.observed_count},
                        {"completed_points", p.sampled_model.completed_count}};
  j["chosen"] = p.ok() ? chosen_json(p) : json(nullptr);
  j["arm_checked"] = p.arm_checked;
  j["trajectory"] = p.trajectory.empty() ? json(nullptr) : trajectory_json(p.trajectory);
  j["refinement"] = refinement_json(p.orientation_search);
  json timings = json::object();
  for (const auto& [k, v] : p.timings) timings[k] = v;
  j["timings_s"] = timings;
  j["schema"] = "graspxfer.plan/2";
  return j;
}
}  // namespace

std::string to_json(const GraspPlan& plan) { return plan_json(plan).dump(2); }

std::string to_json(const ScenePlan& plan) {
  json j;
  j["status"] = to_string(plan.status);
  j["message"] = plan.message;
  j["chosen_object"] = plan.chosen_object;
  json objs = json::array();
  for (std::size_t i = 0; i < plan.objects.size(); ++i) {
    json o = plan_json(plan.objects[i]);
    const int k = i < plan.object_indices.size() ? plan.object_indices[i] : static_cast<int>(i);
    o["segmentation_index"] = k;
    if (k >= 0 && static_cast<std::size_t>(k) < plan.segmentation.objects.size()) {
      const auto& s = plan.segmentation.objects[static_cast<std::size_t>(k)];
      o["centroid_camera_m"] = {s.centroid.x(), s.centroid.y(), s.centroid.z()};
      o["scene_points"] = s.indices.size();
    }
    if (static_cast<std::size_t>(k) < plan.covered.size()) {
      o["covered"] = plan.covered[static_cast<std::size_t>(k)];
      o["top_height_m"] = plan.top_height[static_cast<std::size_t>(k)];
    }
    o["skipped"] = i < plan.skipped.size() ? plan.skipped[i] : std::string();
    if (i < plan.choice_scores.size() && std::isfinite(plan.choice_scores[i]))
      o["choice_score"] = plan.choice_scores[i];
    objs.push_back(o);
  }
  j["objects"] = objs;
  json timings = json::object();
  for (const auto& [k, v] : plan.timings) timings[k] = v;
  j["timings_s"] = timings;
  j["schema"] = "graspxfer.scene_plan/2";
  return j.dump(2);
}

}  // namespace graspxfer
