#pragma once
// Private: the field lists, with their ranges, of the options structs of the perception layer
// (core/detail/fields.hpp says how they are used).
#include <graspxfer/perception/perception.hpp>

#include <cmath>

#include "core/detail/fields.hpp"

namespace graspxfer::fields {

template <>
struct Fields<perception::OrientedBox> {
  using S = perception::OrientedBox;
  static constexpr const char* name = "OrientedBox";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(center, finite);
    GX_FIELD(rotation);
    GX_FIELD(extents, non_negative);  // and positive where it crops (check_config)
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
    GX_FIELD(background_distance, positive);
    GX_FIELD(max_planes, at_least(0));
    GX_FIELD(plane_distance, positive);
    GX_FIELD(plane_noise_sigmas, non_negative);
    GX_FIELD(plane_iterations, at_least(1));
    GX_FIELD(plane_min_fraction, in(0, 1));
    GX_FIELD(low_part_sigmas, non_negative);
    GX_FIELD(remove_below_plane);
    GX_FIELD(plane_axis, finite);
    GX_FIELD(plane_angle, non_negative);
    GX_FIELD(voxel_size, non_negative);
    GX_FIELD(outlier_neighbours, at_least(0));
    GX_FIELD(outlier_std_ratio, non_negative);
    GX_FIELD(cluster_eps, positive);
    GX_FIELD(cluster_min_points, at_least(1));
    GX_FIELD(crease_angle, non_negative);
    GX_FIELD(crease_fraction, in(0, 1));
    GX_FIELD(method);
    GX_FIELD(supervoxel_seed, positive);
    GX_FIELD(color_importance, non_negative);
    GX_FIELD(spatial_importance, non_negative);
    GX_FIELD(normal_importance, non_negative);
    GX_FIELD(concavity_tolerance, in(0, M_PI, "in [0, pi] rad"));
    GX_FIELD(min_segment_supervoxels, at_least(0));
    GX_FIELD(join_smooth_seams);
    GX_FIELD(seam_color_distance, non_negative);
    GX_FIELD(merge_containers);
    GX_FIELD(container_score, in(-1, 1));
    GX_FIELD(container_distance, non_negative);
    GX_FIELD(color_uniformity, non_negative);
    GX_FIELD(split_colours);
    GX_FIELD(join_occluded);
    GX_FIELD(occluded_gap, non_negative);
    GX_FIELD(occluded_color_distance, non_negative);
    GX_FIELD(min_cluster_points, at_least(1));
    GX_FIELD(max_cluster_points, at_least(1));
    GX_FIELD(normal_radius, positive);
    GX_FIELD(viewpoint, finite);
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

}  // namespace graspxfer::fields
