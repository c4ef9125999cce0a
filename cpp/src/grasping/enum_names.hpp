#pragma once
// Private: the name tables of the grasping layer's enums (core/detail/enum_names.hpp).
#include <graspxfer/grasping/collision.hpp>
#include <graspxfer/grasping/orientation_search.hpp>
#include <graspxfer/grasping/quality.hpp>

#include "core/detail/enum_names.hpp"

namespace graspxfer::enums {

template <>
struct Names<QualityStatus> {
  static constexpr Name<QualityStatus> values[] = {
      {QualityStatus::Ok, "ok", nullptr},
      {QualityStatus::NoContact, "no_contact", "a side has no object point near the axis"},
      {QualityStatus::TooWide, "too_wide", "contacts farther apart than the maximum opening"},
      {QualityStatus::OffAxis, "off_axis", "a contact lies too far from the closing axis"},
      {QualityStatus::OutsideFrictionCone, "outside_friction_cone",
       "a contact normal is farther than atan(friction) from the closing axis"},
  };
};

template <>
struct Names<OrientationSearchStatus> {
  static constexpr Name<OrientationSearchStatus> values[] = {
      {OrientationSearchStatus::Ok, "ok", nullptr},
      {OrientationSearchStatus::NoCandidates, "no_candidates", "nothing to search (empty, or all skipped)"},
      {OrientationSearchStatus::NoneFeasible, "none_feasible", "no searched candidate has a feasible orientation"},
  };
};

template <>
struct Names<GripperPart> {
  static constexpr Name<GripperPart> values[] = {
      {GripperPart::Palm, "palm", nullptr},
      {GripperPart::FingerNegative, "finger_negative", "the finger on the -y side"},
      {GripperPart::FingerPositive, "finger_positive", "the finger on the +y side"},
  };
};

template <>
struct Names<Obstacle> {
  static constexpr Name<Obstacle> values[] = {
      {Obstacle::Object, "object", nullptr},
      {Obstacle::Table, "table", nullptr},
      {Obstacle::KeepOut, "keep_out", nullptr},
      {Obstacle::Scene, "scene", "the rest of the scene: other objects, clutter"},
  };
};

}  // namespace graspxfer::enums
