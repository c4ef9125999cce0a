#pragma once
/// Model-free grasps: parallel-jaw grasps sampled on an object cloud alone, for an object no
/// template explains (after GPD, ten Pas et al., IJRR 2017: candidates from surface points and
/// their normals, kept where the region between the fingers holds the part).
///
/// The object model: the observed points and, when the supporting plane is known, the support
/// completion: one camera sees a resting object from above or from the side, and what it does not
/// see below the seen surface is assumed to reach down to the table (the object's footprint swept
/// up to the seen height). The footprint is the observed points projected onto the table on a grid
/// of `completion_step`; every cell on its outline becomes a column of points from the table up to
/// the highest point seen over it, with the outline's outward normal (horizontal). A box seen from
/// straight above gets its four walls, a can seen from one side its far side. Where the object
/// overhangs (a handle, a bowl's rim) the completion is conservative: it fills the space below,
/// which the collision check then keeps the fingers out of. With the camera's position
/// (`viewpoint`), an outline cell that faces away from the camera and hides more than two cells of
/// table beyond it is a limb when the surface seen around it turns away from the camera's rays
/// (mean |cos| under 0.35, the median over its hidden neighbours within two cells): an apple or a
/// can lying down seen at 45 degrees, whose far side goes on behind what the camera sees. A wall
/// swept down from the limb would lie inside the part (grasps closing on it are too narrow and
/// push the part on the approach), so a limb's wall goes where the far side of a round part of
/// that height would be: h (1 - sin el) / (1 + cos el) further along the ray, h the limb's height
/// above the table, el the ray's elevation (exact for a ball or a can lying across the view). The
/// far edge of a box's top face, which the camera sees face on, keeps its wall. The planner passes
/// its viewpoint (CompletionOptions::viewpoint) only for a cloud that is one camera's view
/// (is_single_view, visibility.hpp); a cloud fused from all round keeps every wall.
///
/// Candidates (sample_grasps): seed points spread over the model (farthest-point subsample), each
/// with its outward normal n; the closing axis is y = -n (the -y jaw presses on the seed), the far
/// contact the first model point along the axis, within the opening, whose normal faces +y within
/// atan(friction); the grasp centre lies midway (then on the midpoint of the two contacts the
/// evaluator finds, so that both jaws touch at once), the approach z is the direction perpendicular to
/// y nearest straight down onto the table (without a plane: away from the viewpoint), and near the
/// table the centre is raised so that the fingertips clear it. The jaws must pass the part where it
/// is widest: where the model, within the pads' width and above the fingertips, reaches further
/// along the axis than the contacts without a gap a finger could enter (the rounded top edge of a
/// flat bar is narrower than the bar), the grasp is widened and centred on that extent, or dropped
/// beyond the opening (the region between the fingers holds the part, as GPD asks). With a table, seeds whose normal
/// leaves the table plane by more than `max_axis_tilt` are skipped (the jaws close across the part,
/// not top to bottom). Each candidate is evaluated (quality.hpp) on the model; valid ones are
/// ranked by their antipodal score minus `com_weight` times the distance of the grasp centre from
/// the model's centroid over the model's RMS radius (a grasp far from the centre of mass is
/// twisted out of the pads by gravity), and the best `max_grasps` at least `min_separation` apart
/// are returned, best first. The orientation search (refinement.hpp) then turns each about its
/// closing axis for reachability and collision, as it does transferred grasps.
#include <graspxfer/core/grasp.hpp>
#include <graspxfer/core/types.hpp>
#include <graspxfer/grasping/quality.hpp>

#include <optional>
#include <vector>

namespace graspxfer {

/// Options of sample_grasps() and support_completion(). Lengths in metres, angles in radians.
struct SamplingOptions {
  int num_seeds = 300;       ///< seed points (farthest-point subsample of the model)
  int max_grasps = 30;       ///< best sampled grasps returned (handed to the orientation search)
  double min_width = 0.004;  ///< the thinnest part the jaws close on (contact distance)
  double min_separation =
      0.008;  ///< grasp centres of returned grasps at least this far apart (or closing axes > 20 deg apart)
  double max_axis_tilt =
      0.5236;               ///< with a table: seeds whose normal leaves the table plane by more are skipped (30 deg)
  double com_weight = 0.5;  ///< ranking: antipodal score - com_weight * |centre - centroid| / rms_radius
  bool support_completion =
      true;  ///< with a table: add the swept footprint outline (support_completion()) to the model
  double completion_step = 0.004;  ///< grid cell and column spacing of the support completion
  double tip_clearance = 0.003;    ///< with a table: the grasp centre is raised to finger_tip + this above it
  double finger_tip =
      0.010;  ///< how far the fingertips reach beyond the grasp centre (the planner sets GripperModel::finger_tip)
  double finger_width =
      0.022;  ///< the pads' extent across the closing axis (the planner sets GripperModel::finger_width)
};

/// Throws std::invalid_argument naming the first invalid field of `options` (prefixed by `name`).
void check_sampling_options(const SamplingOptions& options, const char* name = "sampling");

/// An object model without a template: the observation plus the swept footprint outline.
struct SupportModel {
  Cloud points;                      ///< observed points (input order), then the completion's points
  Cloud normals;                     ///< unit normals (observed: as given; completion: horizontal, outward)
  Eigen::Index observed_count = 0;   ///< rows from the observation
  Eigen::Index completed_count = 0;  ///< rows the support completion added
};

/// The observed cloud (camera frame) with its normals completed down to `table_plane` (a, b, c, d;
/// (a, b, c) away from the table) as the class comment says; without a plane (or with
/// options.support_completion off) the observation alone. `viewpoint` (the camera, in the cloud's
/// frame): limbs are told from edges; without it every outline cell gets its wall. Throws
/// std::invalid_argument on bad input.
SupportModel support_completion(const CloudRef& cloud, const CloudRef& normals,
                                const std::optional<Eigen::Vector4d>& table_plane, const SamplingOptions& options = {},
                                const std::optional<Eigen::Vector3d>& viewpoint = std::nullopt);

/// Sampled grasps on a model, best first.
struct SampledGrasps {
  std::vector<Grasp> grasps;            ///< T_cloud_grasp, named "sampled<k>", width = the distance of the two contacts
  std::vector<GraspQuality> qualities;  ///< their evaluation on the model
  std::vector<double> scores;           ///< the ranking score (see the class comment), descending
  int seeds = 0;                        ///< seed points tried
  int candidates = 0;                   ///< seeds that gave a far contact (evaluated)
  int valid = 0;                        ///< candidates that passed the quality stage
  double seconds = 0.0;                 ///< wall time
};

/// Samples grasps on `model` (points and unit normals, e.g. support_completion()'s) with its
/// evaluator (built on the same model: contacts, friction, max opening). `viewpoint` is the camera
/// in the model's frame (the approach when there is no table). Deterministic.
SampledGrasps sample_grasps(const SupportModel& model, const GraspEvaluator& evaluator,
                            const std::optional<Eigen::Vector4d>& table_plane,
                            const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero(),
                            const SamplingOptions& options = {});

}  // namespace graspxfer
