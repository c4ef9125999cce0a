#pragma once
// Private: the name tables of the robot layer's enums (core/detail/enum_names.hpp).
#include <graspxfer/robot/kinematics.hpp>

#include "core/detail/enum_names.hpp"

namespace graspxfer::enums {

template <>
struct Names<IkMethod> {
  static constexpr Name<IkMethod> values[] = {
      {IkMethod::Auto, "auto", nullptr},
      {IkMethod::Analytic, "analytic", nullptr},
      {IkMethod::Dls, "dls", nullptr},
      {IkMethod::KdlNr, "kdl_nr", nullptr},
  };
};

template <>
struct Names<IkStatus> {
  static constexpr Name<IkStatus> values[] = {
      {IkStatus::Solved, "solved", "reaches the pose within tolerance and the joint limits"},
      {IkStatus::Unreachable, "unreachable", "(analytic) no configuration reaches the pose"},
      {IkStatus::JointLimits, "joint_limits", "(analytic) reachable, but only outside the joint limits"},
      {IkStatus::NotConverged, "not_converged", "(numeric) no solution within the budget"},
  };
};

template <>
struct Names<LinkShape> {
  static constexpr Name<LinkShape> values[] = {
      {LinkShape::Mesh, "mesh", "triangles"},
      {LinkShape::Box, "box", "size = edge lengths"},
      {LinkShape::Cylinder, "cylinder", "size = (radius, length, 0), axis z"},
      {LinkShape::Sphere, "sphere", "size = (radius, 0, 0)"},
      {LinkShape::Capsule, "capsule", "size = (radius, segment length, 0), axis z"},
  };
};

template <>
struct Names<LinkSimplification> {
  static constexpr Name<LinkSimplification> values[] = {
      {LinkSimplification::None, "none", "the mesh as given"},
      {LinkSimplification::Capsule, "capsule", "the capsule about the principal axis that contains the mesh"},
  };
};

}  // namespace graspxfer::enums
