#pragma once
// Private: the field lists, with their ranges, of the planner layer's options and of PlannerConfig,
// and (by including them) those of every layer below (core/detail/fields.hpp says how they are used).
#include <graspxfer/planner/arm.hpp>
#include <graspxfer/planner/planner.hpp>

#include <cmath>

#include "grasping/fields.hpp"
#include "perception/fields.hpp"
#include "recognition/fields.hpp"
#include "registration/fields.hpp"
#include "robot/fields.hpp"

namespace graspxfer::fields {

template <>
struct Fields<LinkPair> {
  using S = LinkPair;
  static constexpr const char* name = "LinkPair";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(a);
    GX_FIELD(b);
  }
};

template <>
struct Fields<ArmOptions> {
  using S = ArmOptions;
  static constexpr const char* name = "ArmOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(enabled);
    GX_FIELD(self_collision);
    GX_FIELD(lift_height, in(0, 2, "in [0, 2] m"));
    GX_FIELD(path_step, in(1e-4, 0.5, "in [0.0001, 0.5] m"));
    GX_FIELD(max_joint_step, in(1e-3, M_PI, "in [0.001, pi] rad"));
    GX_FIELD(max_deviation, in(1e-5, 0.5, "in [0.00001, 0.5] m"));
    GX_FIELD(obstacle_resolution, in(1e-3, 1, "in [0.001, 1] m"));
    GX_FIELD(allowed_collisions, at_most_items(1000));
  }
};

template <>
struct Fields<PlannerConfig> {
  using S = PlannerConfig;
  static constexpr const char* name = "PlannerConfig";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(T_base_camera);
    GX_FIELD(T_flange_grasp);
    GX_FIELD(ik_seed, finite);
    GX_FIELD(keep_out, at_most_items(1000));
    GX_FIELD(rank_by);
    GX_FIELD(max_distortion, at_least(1, "a finite s_max / s_min >= 1"));
    GX_FIELD(level_near_table, in(0, M_PI / 2, "in [0, pi/2] rad"));
    GX_FIELD(table_plane, finite);
    GX_FIELD(plan_all_objects);
    GX_FIELD(prefer_accessible);
    GX_FIELD(max_covered, in(0, 1));
    GX_FIELD(local_cut);
    GX_FIELD(avoid_other_objects);
    GX_FIELD(template_fallbacks, in(0, 1e6));
    GX_FIELD(min_object_points, at_least(kMinTemplatePoints));
    GX_FIELD(unknown_objects);
    GX_FIELD(sample_on_failure);
    GX_FIELD(prefer_known);
    GX_FIELD(num_threads, in(0, 4096));
    GX_FIELD(segmentation);
    GX_FIELD(recognition);
    GX_FIELD(quality);
    GX_FIELD(gripper);
    GX_FIELD(collision);
    GX_FIELD(completion);
    GX_FIELD(pose_refinement);
    GX_FIELD_WAS(orientation_search, "refinement");  // the eq. 21 search, "refinement" up to 0.2
    GX_FIELD(arm);
    GX_FIELD(sampling);
    GX_FIELD(ik);
  }
};

}  // namespace graspxfer::fields
