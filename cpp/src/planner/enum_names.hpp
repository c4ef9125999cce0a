#pragma once
// Private: the tables of every layer below, and the name tables of the planner layer's enums
// (core/detail/enum_names.hpp).
#include <graspxfer/planner/planner.hpp>

#include "core/detail/enum_names.hpp"
#include "grasping/enum_names.hpp"
#include "perception/enum_names.hpp"
#include "recognition/enum_names.hpp"
#include "registration/enum_names.hpp"
#include "robot/enum_names.hpp"

namespace graspxfer::enums {

template <>
struct Names<RankBy> {
  static constexpr Name<RankBy> values[] = {
      {RankBy::Isotropy, "isotropy", "eq. 20, the paper's choice"},
      {RankBy::Epsilon, "epsilon", "Ferrari-Canny L1"},
      {RankBy::Antipodal, "antipodal", "how far inside the friction cones the contact normals lie (default)"},
  };
};

template <>
struct Names<PlanStatus> {
  static constexpr Name<PlanStatus> values[] = {
      {PlanStatus::Ok, "ok", "an executable grasp was chosen"},
      {PlanStatus::NoObject, "no_object", "plan_scene(): segmentation found no object"},
      {PlanStatus::TooFewPoints, "too_few_points", "the object cloud is too small to register"},
      {PlanStatus::UnknownCategory, "unknown_category",
       "no template is close enough (RecognitionResult.known is false)"},
      {PlanStatus::NoValidGrasp, "no_valid_grasp", "every transferred grasp failed the quality stage"},
      {PlanStatus::NoFeasibleGrasp, "no_feasible_grasp",
       "no orientation of any valid grasp is reachable without collision"},
  };
};

template <>
struct Names<UnknownObjects> {
  static constexpr Name<UnknownObjects> values[] = {
      {UnknownObjects::Sample, "sample", "plan grasps sampled on the object's own cloud (default)"},
      {UnknownObjects::Skip, "skip", "no grasp (unknown_category), the paper's behaviour"},
  };
};

template <>
struct Names<GraspSource> {
  static constexpr Name<GraspSource> values[] = {
      {GraspSource::None, "none", "no grasp was planned"},
      {GraspSource::Transferred, "transferred", "a template's taught grasps carried by the warp"},
      {GraspSource::Sampled, "sampled", "sampled on the object cloud alone"},
  };
};

}  // namespace graspxfer::enums
