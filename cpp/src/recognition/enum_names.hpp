#pragma once
// Private: the name tables of the recognition layer's enums (core/detail/enum_names.hpp).
#include <graspxfer/recognition/recognition.hpp>

#include "core/detail/enum_names.hpp"

namespace graspxfer::enums {

template <>
struct Names<Criterion> {
  static constexpr Name<Criterion> values[] = {
      {Criterion::Deformation, "deformation",
       "D of the full warp + strain_weight * strain * rms_radius(object) (default)."},
      {Criterion::Rigid, "rigid", "D after the rigid (similarity) stage."},
      {Criterion::Nonrigid, "nonrigid", "D after the composed rigid + non-rigid warp (eq. 19 literally)."},
  };
};

}  // namespace graspxfer::enums
