#pragma once
// Private: the field lists, with their ranges, of the options structs of the recognition layer
// (core/detail/fields.hpp says how they are used).
#include <graspxfer/recognition/recognition.hpp>
#include <graspxfer/recognition/templates.hpp>

#include <cmath>

#include "core/fields.hpp"

namespace graspxfer::fields {

template <>
struct Fields<AlignOptions> {
  using S = AlignOptions;
  static constexpr const char* name = "AlignOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(yaw_steps, in(1, 3600));
    GX_FIELD(flips);
    GX_FIELD(match_all_axes);
    GX_FIELD(coarse_points, in(10, 1e6));
    GX_FIELD(coarse_iterations, in(1, 1e6));
    GX_FIELD(coarse_sigma2, above(0, 100, "positive and at most 100 (units of the object's squared RMS radius)"));
    GX_FIELD(keep, in(1, 10000));
    GX_FIELD(fine_points, in(10, 1e6));
    GX_FIELD(fine_iterations, in(0, 1e6));
    GX_FIELD(scale);
    GX_FIELD(nonrigid);
    GX_FIELD(beta, positive);
    GX_FIELD_AS(lambda, "lam", kBoth, positive);  // `lambda` is a Python keyword; cpd.nonrigid's argument is `lam` too
    GX_FIELD(nonrigid_points, in(10, 1e6));
    GX_FIELD(nonrigid_target_points, in(10, 1e6));
    GX_FIELD(nonrigid_iterations, in(1, 1e6));
    GX_FIELD(nonrigid_starts, in(1, 10000));
    GX_FIELD(extra_starts, in(0, 10000));
    GX_FIELD(extra_start_strain, non_negative);
    GX_FIELD(strain_weight, non_negative);
    GX_FIELD(w, below(0, 1));
    GX_FIELD(tol, positive);
    GX_FIELD_AS(num_threads, nullptr, kPython, at_least(0));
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
    GX_FIELD(unknown_threshold, positive);
    GX_FIELD(coverage_weight, non_negative);
    GX_FIELD(min_rigid_coverage, in(0, 1));
    GX_FIELD(shape_weight, non_negative);
    GX_FIELD(shape_radius, positive);
    GX_FIELD(intrinsic_weight, non_negative);
    GX_FIELD(intrinsic_points, in(10, 1e6));
    GX_FIELD(visible_only);
    GX_FIELD(viewpoint, finite);
    GX_FIELD(max_size_ratio, non_negative);
    GX_FIELD(shortlist);
    GX_FIELD(shortlist_min, in(1, 1e6));
    GX_FIELD(shortlist_margin, non_negative);
    GX_FIELD_AS(num_threads, nullptr, kPython, at_least(0));
  }
};

}  // namespace graspxfer::fields
