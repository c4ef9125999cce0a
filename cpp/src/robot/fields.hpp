#pragma once
// Private: the field lists, with their ranges, of the options structs of the robot layer
// (core/detail/fields.hpp says how they are used).
#include <graspxfer/robot/kinematics.hpp>

#include <cmath>

#include "core/detail/fields.hpp"

namespace graspxfer::fields {

template <>
struct Fields<IkOptions> {
  using S = IkOptions;
  static constexpr const char* name = "IkOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(method);
    GX_FIELD(position_tolerance,
             above(0, kIkMaxPositionTolerance,
                   "positive and at most 0.001 m (a grasp pose missed by more is not the planned grasp)"));
    GX_FIELD(orientation_tolerance, above(0, kIkMaxOrientationTolerance, "positive and at most 0.01 rad"));
    GX_FIELD(timeout, non_negative);
    GX_FIELD(max_iterations, in(1, 1e8));
    GX_FIELD(random_seed);
  }
};

}  // namespace graspxfer::fields
