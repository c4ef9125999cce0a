#pragma once
// Private: the field lists, with their ranges, of the options structs of the grasping layer
// (core/detail/fields.hpp says how they are used).
#include <graspxfer/grasping/collision.hpp>
#include <graspxfer/grasping/completion.hpp>
#include <graspxfer/grasping/orientation_search.hpp>
#include <graspxfer/grasping/pose_refinement.hpp>
#include <graspxfer/grasping/quality.hpp>
#include <graspxfer/grasping/sampling.hpp>

#include <cmath>

#include "core/detail/fields.hpp"

namespace graspxfer::fields {

/// An odd count of poses per axis of the local search: the transferred pose is the middle one.
inline constexpr Range kPoseSteps = odd_in(1, 51, "an odd count in [1, 51] (the transferred pose is the middle one)");
/// A length of a parallel-jaw gripper for parts on a table: none beyond a metre.
inline constexpr Range kGripperLength = above(0, 1, "positive and at most 1 m (lengths are in metres)");

template <>
struct Fields<CompletionOptions> {
  using S = CompletionOptions;
  static constexpr const char* name = "CompletionOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(enabled);
    GX_FIELD(viewpoint, finite);
    GX_FIELD(sensor_noise, non_negative);
    GX_FIELD(duplicate_radius, non_negative);
    GX_FIELD(normal_radius, non_negative);
    GX_FIELD(max_distortion, at_least(1, "a finite s_max / s_min >= 1"));
  }
};

template <>
struct Fields<PoseRefinementOptions> {
  using S = PoseRefinementOptions;
  static constexpr const char* name = "PoseRefinementOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(enabled);
    GX_FIELD(fallback);
    GX_FIELD(max_closing_shift, non_negative);
    GX_FIELD(max_approach_shift, non_negative);
    GX_FIELD(max_rotation, in(0, M_PI / 2, "in [0, pi/2] rad"));
    GX_FIELD(max_tilt, in(0, M_PI / 2, "in [0, pi/2] rad"));
    GX_FIELD(closing_steps, kPoseSteps);
    GX_FIELD(approach_steps, kPoseSteps);
    GX_FIELD(rotation_steps, kPoseSteps);
    GX_FIELD(tilt_steps, kPoseSteps);
    GX_FIELD(robust_steps, in(1, 25));
    GX_FIELD(antipodal_weight, non_negative);
    GX_FIELD(displacement_weight, non_negative);
    GX_FIELD(part_radius, non_negative);
  }
};

template <>
struct Fields<QualityOptions> {
  using S = QualityOptions;
  static constexpr const char* name = "QualityOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(search_radius, positive);
    GX_FIELD(contact_depth, non_negative);
    GX_FIELD(axis_tolerance, non_negative);
    GX_FIELD_AS(max_opening, nullptr, kPython, positive);  // the planner takes it from the gripper
    GX_FIELD(friction, positive);
    GX_FIELD(torsional_friction, non_negative);
    GX_FIELD(friction_cone_edges, in(3, 64));
    GX_FIELD(oriented_normals);
    GX_FIELD(ignore_approach_tilt);
    GX_FIELD(characteristic_length, non_negative);
    GX_FIELD(centre_of_mass, finite);
    GX_FIELD_AS(num_threads, nullptr, kPython, at_least(0));
  }
};

template <>
struct Fields<GripperModel> {
  using S = GripperModel;
  static constexpr const char* name = "GripperModel";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(max_opening, kGripperLength);
    GX_FIELD(clearance, in(0, 1, "in [0, 1] m"));
    GX_FIELD(finger_width, kGripperLength);
    GX_FIELD(finger_thickness, kGripperLength);
    GX_FIELD(finger_length, kGripperLength);
    GX_FIELD(finger_tip, finite);
    GX_FIELD(palm_size, kGripperLength);
  }
};

template <>
struct Fields<KeepOutBox> {
  using S = KeepOutBox;
  static constexpr const char* name = "KeepOutBox";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(center, finite);
    GX_FIELD(rotation);
    GX_FIELD(extents, above(0, 100, "positive and at most 100 m on every side"));
  }
};

template <>
struct Fields<CollisionSceneOptions> {
  using S = CollisionSceneOptions;
  static constexpr const char* name = "CollisionSceneOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(resolution, positive);
    GX_FIELD_AS(table_plane, nullptr, kPython, finite);  // the planner uses PlannerConfig::table_plane
    GX_FIELD_AS(num_threads, nullptr, kPython, at_least(0));
    GX_FIELD_AS(keep_out, nullptr, kPython, at_most_items(1000));  // the planner uses PlannerConfig::keep_out
  }
};

template <>
struct Fields<OrientationSearchOptions> {
  using S = OrientationSearchOptions;
  static constexpr const char* name = "OrientationSearchOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(num_rotations, in(1, 3600));
    GX_FIELD(include_flipped);
    GX_FIELD(infeasible_cost, between(1, kInf, "finite and above 1, the largest deviation"));
    GX_FIELD(skip_negative_quality);
    GX_FIELD(max_candidates, in(0, 1e9));
    GX_FIELD(exhaustive);
    GX_FIELD(backoff_step, non_negative);
    GX_FIELD(min_tip_reach, in(-1, 1, "finite and within +- 1 m (metres)"));
    GX_FIELD(prefer_full_depth);
    GX_FIELD(min_pad_cover, in(0, 1));
    GX_FIELD(approach_distance, in(0, 2, "in [0, 2] m"));
    GX_FIELD_AS(T_grasp_tcp, nullptr, kPython);  // the planner uses PlannerConfig::T_flange_grasp
    GX_FIELD(approach_cone_axis, finite);
    GX_FIELD(approach_cone_angle, above(0, M_PI, "in (0, pi] rad"));
    GX_FIELD(min_approach_elevation, in(-M_PI / 2, M_PI / 2, "in [-pi/2, pi/2] rad"));
  }
};

template <>
struct Fields<SamplingOptions> {
  using S = SamplingOptions;
  static constexpr const char* name = "SamplingOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(num_seeds, in(1, 100000));
    GX_FIELD(max_grasps, in(1, 10000));
    GX_FIELD(min_width, non_negative);
    GX_FIELD(min_separation, non_negative);
    GX_FIELD(max_axis_tilt, in(0, M_PI / 2, "in [0, pi/2] rad"));
    GX_FIELD(com_weight, non_negative);
    GX_FIELD(support_completion);
    GX_FIELD(completion_step, in(5e-4, 0.1, "in [0.0005, 0.1] m"));
    GX_FIELD(tip_clearance, non_negative);
    GX_FIELD_AS(finger_tip, nullptr, kPython, non_negative);  // the planner uses GripperModel::finger_tip
    GX_FIELD_AS(finger_width, nullptr, kPython, positive);    // the planner uses GripperModel::finger_width
  }
};

}  // namespace graspxfer::fields
