#pragma once
// Private: the field lists, with their ranges, of the options structs of the core layer
// (core/detail/fields.hpp says how they are used).
#include <graspxfer/core/visibility.hpp>

#include <cmath>

#include "core/detail/fields.hpp"

namespace graspxfer::fields {

template <>
struct Fields<VisibilityOptions> {
  using S = VisibilityOptions;
  static constexpr const char* name = "VisibilityOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD_AS(viewpoint, nullptr, kPython, finite);
    GX_FIELD_AS(angle, nullptr, kPython, below(0, M_PI / 2, "in [0, pi/2) rad (0 = from the point spacing)"));
    GX_FIELD_AS(depth_tolerance, nullptr, kPython, non_negative);
    GX_FIELD_AS(backface_cosine, nullptr, kPython, in(-1, 1));
  }
};

}  // namespace graspxfer::fields
