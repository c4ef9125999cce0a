#pragma once
// Private: the one list of fields of each options struct. planner_config.cpp reads and writes
// config files (JSON/YAML) from it; the Python bindings (bindings/fields.hpp) bind every attribute
// and the keyword constructor from it; the per-field docs are the header comments of the members
// (scripts/gen_option_docs.py). A field is listed once, in declaration order.
//
//   Fields<S>::visit(f) calls f(Field, &S::member) for every field of S.
//
// The config key is the C++ member name. A field whose Python attribute must differ (a Python
// keyword) says so with its `python` name; a field that belongs to the call and not to the cell's
// configuration (thread counts, values the planner fills in itself) is kPython: bound, but not in
// config files.
#include <graspxfer/core/visibility.hpp>
#include <graspxfer/grasping/collision.hpp>
#include <graspxfer/grasping/completion.hpp>
#include <graspxfer/grasping/pose_refinement.hpp>
#include <graspxfer/grasping/quality.hpp>
#include <graspxfer/grasping/refinement.hpp>
#include <graspxfer/perception/perception.hpp>
#include <graspxfer/planner/arm.hpp>
#include <graspxfer/planner/planner.hpp>
#include <graspxfer/recognition/recognition.hpp>
#include <graspxfer/registration/registration.hpp>
#include <graspxfer/robot/kinematics.hpp>

#include <type_traits>
#include <utility>

namespace graspxfer::fields {

/// Where a field appears: config files, Python, or both (the default).
enum Use : unsigned { kConfig = 1u, kPython = 2u, kBoth = 3u };

struct Field {
  const char* key;     ///< config key; the C++ member name
  const char* python;  ///< Python attribute name where it differs from `key`, else null
  Use use;

  constexpr explicit Field(const char* k, const char* p = nullptr, Use u = kBoth) : key(k), python(p), use(u) {}

  const char* python_name() const { return python ? python : key; }
  bool in_config() const { return (use & kConfig) != 0u; }
  bool in_python() const { return (use & kPython) != 0u; }
};

/// Specialised below for every struct with a field list: `name` (its Python class name) and
/// `template <class F> static void visit(F&& f)`.
template <class S>
struct Fields;

template <class S, class = void>
struct has_fields : std::false_type {};
template <class S>
struct has_fields<S, std::void_t<decltype(Fields<S>::name)>> : std::true_type {};
template <class S>
constexpr bool has_fields_v = has_fields<S>::value;

// Inside a visit() whose struct is `S`: GX_FIELD(member), or GX_FIELD_AS(member, python name, use).
// The member pointer is always one of S, also for a member S inherits (cpd::RigidOptions::w).
#define GX_MEMBER(member) static_cast<decltype(std::declval<S&>().member) S::*>(&S::member)
#define GX_FIELD(member) f(::graspxfer::fields::Field{#member}, GX_MEMBER(member))
#define GX_FIELD_AS(member, python, use) f(::graspxfer::fields::Field{#member, python, use}, GX_MEMBER(member))

template <>
struct Fields<perception::OrientedBox> {
  using S = perception::OrientedBox;
  static constexpr const char* name = "OrientedBox";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(center);
    GX_FIELD(rotation);
    GX_FIELD(extents);
  }
};

template <>
struct Fields<perception::SegmentationConfig> {
  using S = perception::SegmentationConfig;
  static constexpr const char* name = "SegmentationConfig";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(crop);
    GX_FIELD(roi);
    GX_FIELD(roi_frame);
    GX_FIELD_AS(T_base_camera, nullptr, kPython);  // the planner sets it from PlannerConfig::T_base_camera
    GX_FIELD(background_distance);
    GX_FIELD(max_planes);
    GX_FIELD(plane_distance);
    GX_FIELD(plane_noise_sigmas);
    GX_FIELD(plane_iterations);
    GX_FIELD(plane_min_fraction);
    GX_FIELD(low_part_sigmas);
    GX_FIELD(remove_below_plane);
    GX_FIELD(plane_axis);
    GX_FIELD(plane_angle);
    GX_FIELD(voxel_size);
    GX_FIELD(outlier_neighbours);
    GX_FIELD(outlier_std_ratio);
    GX_FIELD(cluster_eps);
    GX_FIELD(cluster_min_points);
    GX_FIELD(crease_angle);
    GX_FIELD(crease_fraction);
    GX_FIELD(method);
    GX_FIELD(supervoxel_seed);
    GX_FIELD(color_importance);
    GX_FIELD(spatial_importance);
    GX_FIELD(normal_importance);
    GX_FIELD(concavity_tolerance);
    GX_FIELD(min_segment_supervoxels);
    GX_FIELD(join_smooth_seams);
    GX_FIELD(seam_color_distance);
    GX_FIELD(merge_containers);
    GX_FIELD(container_score);
    GX_FIELD(container_distance);
    GX_FIELD(min_cluster_points);
    GX_FIELD(max_cluster_points);
    GX_FIELD(normal_radius);
    GX_FIELD(viewpoint);
  }
};

template <>
struct Fields<perception::PlaneOptions> {
  using S = perception::PlaneOptions;
  static constexpr const char* name = "PlaneOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD_AS(distance, nullptr, kPython);
    GX_FIELD_AS(noise_sigmas, nullptr, kPython);
    GX_FIELD_AS(max_iterations, nullptr, kPython);
    GX_FIELD_AS(min_fraction, nullptr, kPython);
    GX_FIELD_AS(remove_below, nullptr, kPython);
    GX_FIELD_AS(viewpoint, nullptr, kPython);
    GX_FIELD_AS(axis, nullptr, kPython);
    GX_FIELD_AS(angle, nullptr, kPython);
  }
};

template <>
struct Fields<perception::DbscanOptions> {
  using S = perception::DbscanOptions;
  static constexpr const char* name = "DbscanOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD_AS(eps, nullptr, kPython);
    GX_FIELD_AS(min_points, nullptr, kPython);
    GX_FIELD_AS(crease_angle, nullptr, kPython);
    GX_FIELD_AS(crease_fraction, nullptr, kPython);
  }
};

// The options every CPD variant shares (cpd::Options), listed in each variant's visit().
#define GX_CPD_OPTIONS                        \
  GX_FIELD(w);                                \
  GX_FIELD(tol);                              \
  GX_FIELD(stop);                             \
  GX_FIELD(max_iterations);                   \
  GX_FIELD(normalize);                        \
  GX_FIELD(sigma2);                           \
  GX_FIELD_AS(num_threads, nullptr, kPython); \
  GX_FIELD(estep);                            \
  GX_FIELD(truncation);                       \
  GX_FIELD(precision)

template <>
struct Fields<cpd::RigidOptions> {
  using S = cpd::RigidOptions;
  static constexpr const char* name = "RigidOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(scale);
    GX_CPD_OPTIONS;
  }
};

template <>
struct Fields<cpd::AffineOptions> {
  using S = cpd::AffineOptions;
  static constexpr const char* name = "AffineOptions";
  template <class F>
  static void visit(F&& f) {
    GX_CPD_OPTIONS;
  }
};

template <>
struct Fields<cpd::NonrigidOptions> {
  using S = cpd::NonrigidOptions;
  static constexpr const char* name = "NonrigidOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(beta);
    GX_FIELD_AS(lambda, "lam", kBoth);  // `lambda` is a Python keyword
    GX_FIELD(low_rank);
    GX_FIELD(low_rank_tol);
    GX_FIELD(max_rank);
    GX_CPD_OPTIONS;
  }
};

#undef GX_CPD_OPTIONS

template <>
struct Fields<AlignOptions> {
  using S = AlignOptions;
  static constexpr const char* name = "AlignOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(yaw_steps);
    GX_FIELD(flips);
    GX_FIELD(match_all_axes);
    GX_FIELD(coarse_points);
    GX_FIELD(coarse_iterations);
    GX_FIELD(coarse_sigma2);
    GX_FIELD(keep);
    GX_FIELD(fine_points);
    GX_FIELD(fine_iterations);
    GX_FIELD(scale);
    GX_FIELD(nonrigid);
    GX_FIELD(beta);
    GX_FIELD_AS(lambda, "lam", kBoth);  // `lambda` is a Python keyword; cpd.nonrigid's argument is `lam` too
    GX_FIELD(nonrigid_points);
    GX_FIELD(nonrigid_target_points);
    GX_FIELD(nonrigid_iterations);
    GX_FIELD(nonrigid_starts);
    GX_FIELD(extra_starts);
    GX_FIELD(extra_start_strain);
    GX_FIELD(strain_weight);
    GX_FIELD(w);
    GX_FIELD(tol);
    GX_FIELD_AS(num_threads, nullptr, kPython);
  }
};

template <>
struct Fields<RecognitionOptions> {
  using S = RecognitionOptions;
  static constexpr const char* name = "RecognitionOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(align);
    GX_FIELD(criterion);
    GX_FIELD(unknown_threshold);
    GX_FIELD(coverage_weight);
    GX_FIELD(min_rigid_coverage);
    GX_FIELD(shape_weight);
    GX_FIELD(shape_radius);
    GX_FIELD(intrinsic_weight);
    GX_FIELD(intrinsic_points);
    GX_FIELD(visible_only);
    GX_FIELD(viewpoint);
    GX_FIELD(max_size_ratio);
    GX_FIELD(shortlist);
    GX_FIELD(shortlist_min);
    GX_FIELD(shortlist_margin);
    GX_FIELD_AS(num_threads, nullptr, kPython);
  }
};

template <>
struct Fields<VisibilityOptions> {
  using S = VisibilityOptions;
  static constexpr const char* name = "VisibilityOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD_AS(viewpoint, nullptr, kPython);
    GX_FIELD_AS(angle, nullptr, kPython);
    GX_FIELD_AS(depth_tolerance, nullptr, kPython);
    GX_FIELD_AS(backface_cosine, nullptr, kPython);
  }
};

template <>
struct Fields<CompletionOptions> {
  using S = CompletionOptions;
  static constexpr const char* name = "CompletionOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(enabled);
    GX_FIELD(viewpoint);
    GX_FIELD(sensor_noise);
    GX_FIELD(duplicate_radius);
    GX_FIELD(normal_radius);
    GX_FIELD(max_distortion);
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
    GX_FIELD(max_closing_shift);
    GX_FIELD(max_approach_shift);
    GX_FIELD(max_rotation);
    GX_FIELD(max_tilt);
    GX_FIELD(closing_steps);
    GX_FIELD(approach_steps);
    GX_FIELD(rotation_steps);
    GX_FIELD(tilt_steps);
    GX_FIELD(robust_steps);
    GX_FIELD(antipodal_weight);
    GX_FIELD(displacement_weight);
    GX_FIELD(part_radius);
  }
};

template <>
struct Fields<QualityOptions> {
  using S = QualityOptions;
  static constexpr const char* name = "QualityOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(search_radius);
    GX_FIELD(contact_depth);
    GX_FIELD(axis_tolerance);
    GX_FIELD_AS(max_opening, nullptr, kPython);  // the planner takes it from the gripper
    GX_FIELD(friction);
    GX_FIELD(torsional_friction);
    GX_FIELD(friction_cone_edges);
    GX_FIELD(oriented_normals);
    GX_FIELD(ignore_approach_tilt);
    GX_FIELD(characteristic_length);
    GX_FIELD(centre_of_mass);
    GX_FIELD_AS(num_threads, nullptr, kPython);
  }
};

template <>
struct Fields<GripperModel> {
  using S = GripperModel;
  static constexpr const char* name = "GripperModel";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(max_opening);
    GX_FIELD(clearance);
    GX_FIELD(finger_width);
    GX_FIELD(finger_thickness);
    GX_FIELD(finger_length);
    GX_FIELD(finger_tip);
    GX_FIELD(palm_size);
  }
};

template <>
struct Fields<KeepOutBox> {
  using S = KeepOutBox;
  static constexpr const char* name = "KeepOutBox";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(center);
    GX_FIELD(rotation);
    GX_FIELD(extents);
  }
};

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
    GX_FIELD(lift_height);
    GX_FIELD(path_step);
    GX_FIELD(max_joint_step);
    GX_FIELD(max_deviation);
    GX_FIELD(obstacle_resolution);
    GX_FIELD(allowed_collisions);
  }
};

template <>
struct Fields<CollisionSceneOptions> {
  using S = CollisionSceneOptions;
  static constexpr const char* name = "CollisionSceneOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(resolution);
    GX_FIELD_AS(table_plane, nullptr, kPython);  // the planner uses PlannerConfig::table_plane
    GX_FIELD_AS(num_threads, nullptr, kPython);
    GX_FIELD_AS(keep_out, nullptr, kPython);  // the planner uses PlannerConfig::keep_out
  }
};

template <>
struct Fields<RefinementOptions> {
  using S = RefinementOptions;
  static constexpr const char* name = "RefinementOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(num_rotations);
    GX_FIELD(include_flipped);
    GX_FIELD(infeasible_cost);
    GX_FIELD(skip_negative_quality);
    GX_FIELD(max_candidates);
    GX_FIELD(exhaustive);
    GX_FIELD(backoff_step);
    GX_FIELD(min_tip_reach);
    GX_FIELD(min_pad_cover);
    GX_FIELD(approach_distance);
    GX_FIELD_AS(T_grasp_tcp, nullptr, kPython);  // the planner uses PlannerConfig::T_flange_grasp
    GX_FIELD(approach_cone_axis);
    GX_FIELD(approach_cone_angle);
    GX_FIELD(min_approach_elevation);
  }
};

template <>
struct Fields<SamplingOptions> {
  using S = SamplingOptions;
  static constexpr const char* name = "SamplingOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(num_seeds);
    GX_FIELD(max_grasps);
    GX_FIELD(min_width);
    GX_FIELD(min_separation);
    GX_FIELD(max_axis_tilt);
    GX_FIELD(com_weight);
    GX_FIELD(support_completion);
    GX_FIELD(completion_step);
    GX_FIELD(tip_clearance);
    GX_FIELD_AS(finger_tip, nullptr, kPython);  // the planner uses GripperModel::finger_tip
  }
};

template <>
struct Fields<IkOptions> {
  using S = IkOptions;
  static constexpr const char* name = "IkOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(method);
    GX_FIELD(position_tolerance);
    GX_FIELD(orientation_tolerance);
    GX_FIELD(timeout);
    GX_FIELD(max_iterations);
    GX_FIELD(random_seed);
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
    GX_FIELD(ik_seed);
    GX_FIELD(keep_out);
    GX_FIELD(rank_by);
    GX_FIELD(max_distortion);
    GX_FIELD(level_near_table);
    GX_FIELD(table_plane);
    GX_FIELD(plan_all_objects);
    GX_FIELD(prefer_accessible);
    GX_FIELD(max_covered);
    GX_FIELD(local_cut);
    GX_FIELD(avoid_other_objects);
    GX_FIELD(template_fallbacks);
    GX_FIELD(min_object_points);
    GX_FIELD(unknown_objects);
    GX_FIELD(sample_on_failure);
    GX_FIELD(prefer_known);
    GX_FIELD(num_threads);
    GX_FIELD(segmentation);
    GX_FIELD(recognition);
    GX_FIELD(quality);
    GX_FIELD(gripper);
    GX_FIELD(collision);
    GX_FIELD(completion);
    GX_FIELD(pose_refinement);
    GX_FIELD(refinement);
    GX_FIELD(arm);
    GX_FIELD(sampling);
    GX_FIELD(ik);
  }
};

#undef GX_FIELD
#undef GX_FIELD_AS
#undef GX_MEMBER

}  // namespace graspxfer::fields
