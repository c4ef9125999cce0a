#pragma once
/// Deprecated: the orientation search of eq. 21 is <graspxfer/grasping/orientation_search.hpp>
/// (OrientationSearchOptions, OrientationSearchResult, OrientationSearchStatus,
/// search_orientations). These old names stay until 0.3; PlannerConfig::refinement and
/// GraspPlan::refinement are PlannerConfig::orientation_search and GraspPlan::orientation_search.
#include <graspxfer/grasping/orientation_search.hpp>

namespace graspxfer {

using RefinementOptions [[deprecated("use OrientationSearchOptions")]] = OrientationSearchOptions;
using RefinementResult [[deprecated("use OrientationSearchResult")]] = OrientationSearchResult;
using RefinementStatus [[deprecated("use OrientationSearchStatus")]] = OrientationSearchStatus;

template <class Qualities>
[[deprecated("use search_orientations")]] OrientationSearchResult refine_orientation(
    const std::vector<Grasp>& candidates, const Qualities& qualities, const Eigen::Isometry3d& T_base_object,
    const IkFunction& ik, const CollisionScene* scene = nullptr, const OrientationSearchOptions& options = {},
    const ArmCheckFunction& arm = {}) {
  return search_orientations(candidates, qualities, T_base_object, ik, scene, options, arm);
}

}  // namespace graspxfer
