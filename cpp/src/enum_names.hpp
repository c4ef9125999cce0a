#pragma once
// Private: the one name table of each enum, {value, "snake_name", doc}. to_string() returns the
// name, config files spell the value by it (planner_config.cpp), and the Python bindings name the
// members by it (bindings/fields.hpp: snake_name in PascalCase, "kdl_nr" -> IkMethod.KdlNr; the
// string enums PlanStatus and RankBy have the snake name as their value).
#include <graspxfer/collision.hpp>
#include <graspxfer/kinematics.hpp>
#include <graspxfer/perception.hpp>
#include <graspxfer/planner.hpp>
#include <graspxfer/quality.hpp>
#include <graspxfer/recognition.hpp>
#include <graspxfer/refinement.hpp>

#include <string>
#include <string_view>

namespace graspxfer::enums {

template <class E>
struct Name {
  E value;
  const char* name;  ///< snake_case
  const char* doc;   ///< one line, or null
};

/// Specialised for every named enum: `static constexpr Name<E> values[]`.
template <class E>
struct Names;

template <>
struct Names<perception::Frame> {
  static constexpr Name<perception::Frame> values[] = {
      {perception::Frame::Camera, "camera", nullptr},
      {perception::Frame::Base, "base", nullptr},
  };
};
template <>
struct Names<perception::ClusterMethod> {
  static constexpr Name<perception::ClusterMethod> values[] = {
      {perception::ClusterMethod::Dbscan, "dbscan", "Density clusters cut at sharp concave creases (crease_angle)."},
      {perception::ClusterMethod::Lccp, "lccp",
       "Supervoxels joined across convex connections (LCCP), container insides joined to their outsides."},
  };
};
template <>
struct Names<perception::SegmentationStatus> {
  static constexpr Name<perception::SegmentationStatus> values[] = {
      {perception::SegmentationStatus::Ok, "ok", nullptr},
      {perception::SegmentationStatus::NoPoints, "no_points", nullptr},
      {perception::SegmentationStatus::NoObjects, "no_objects", nullptr},
  };
};
template <>
struct Names<Criterion> {
  static constexpr Name<Criterion> values[] = {
      {Criterion::Deformation, "deformation",
       "D of the full warp + strain_weight * strain * rms_radius(object) (default)."},
      {Criterion::Rigid, "rigid", "D after the rigid (similarity) stage."},
      {Criterion::Nonrigid, "nonrigid", "D after the composed rigid + non-rigid warp (eq. 19 literally)."},
  };
};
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
struct Names<RefinementStatus> {
  static constexpr Name<RefinementStatus> values[] = {
      {RefinementStatus::Ok, "ok", nullptr},
      {RefinementStatus::NoCandidates, "no_candidates", "nothing to search (empty, or all skipped)"},
      {RefinementStatus::NoneFeasible, "none_feasible", "no searched candidate has a feasible orientation"},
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
  };
};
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
      {PlanStatus::UnknownCategory, "unknown_category", "no template is close enough (RecognitionResult.known is false)"},
      {PlanStatus::NoValidGrasp, "no_valid_grasp", "every transferred grasp failed the quality stage"},
      {PlanStatus::NoFeasibleGrasp, "no_feasible_grasp", "no orientation of any valid grasp is reachable without collision"},
  };
};

/// The snake name of `e`, or `fallback` for a value outside the table.
template <class E>
constexpr const char* name_of(E e, const char* fallback = "unknown") {
  for (const auto& n : Names<E>::values)
    if (n.value == e) return n.name;
  return fallback;
}

/// Sets `e` to the value named `s`; false when no value has that name.
template <class E>
bool parse(std::string_view s, E& e) {
  for (const auto& n : Names<E>::values)
    if (s == n.name) {
      e = n.value;
      return true;
    }
  return false;
}

/// The names, each between `quote`s, separated by `sep` and the last two by `last`:
/// choices<IkMethod>("'", ", ", " or ") == "'auto', 'analytic', 'dls' or 'kdl_nr'".
template <class E>
std::string choices(const char* quote = "", const char* sep = ", ", const char* last = ", ") {
  std::string out;
  constexpr std::size_t count = sizeof(Names<E>::values) / sizeof(Names<E>::values[0]);
  for (std::size_t i = 0; i < count; ++i) {
    if (i) out += i + 1 == count ? last : sep;
    out += std::string(quote) + Names<E>::values[i].name + quote;
  }
  return out;
}

/// "kdl_nr" -> "KdlNr": the Python member name.
inline std::string pascal_case(std::string_view snake) {
  std::string out;
  bool up = true;
  for (char c : snake) {
    if (c == '_') {
      up = true;
      continue;
    }
    out += up && c >= 'a' && c <= 'z' ? static_cast<char>(c - 'a' + 'A') : c;
    up = false;
  }
  return out;
}

}  // namespace graspxfer::enums
