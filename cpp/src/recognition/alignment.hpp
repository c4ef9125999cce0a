#pragma once
// Private to recognition: the alignment of one template to one object (coarse hypotheses, rigid
// CPD, non-rigid CPD) on clouds prepared once, shared by align() (alignment.cpp) and the
// Recognizer (recognizer.cpp), which prepares each template once and each object once per call.
#include "graspxfer/recognition/recognition.hpp"

#include "core/detail/point_search.hpp"
#include "core/detail/timer.hpp"

#include <memory>

namespace graspxfer {
namespace recognition_detail {

using detail::Clock;
inline double since(Clock::time_point t0) { return detail::seconds_since(t0); }

constexpr Eigen::Index kMinObjectPoints = 10;

// The object side of an alignment: computed once per recognize() call and shared read-only.
struct ObjectData {
  Cloud full, coarse, fine, nonrigid_target;
  detail::PrincipalAxes axes;
  double rms = 0.0;
  double spacing = 0.0;  // mean nearest-neighbour spacing of the full cloud
  double rms_coarse = 0.0, rms_fine = 0.0;
  std::unique_ptr<detail::KdTree> tree_full, tree_coarse, tree_fine, tree_nonrigid;
  // One camera view (is_single_view): the template-to-object term of D counts only the warped
  // template points visible from `viewpoint`.
  bool single_view = false;
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
};

// The template side of an alignment, which depends only on the template and the options: computed
// once (a Recognizer keeps it) and shared read-only.
struct TemplateData {
  const Template* tmpl = nullptr;
  Cloud coarse, fine, nonrigid;  // farthest-point subsamples (fine / nonrigid empty when unused)
  detail::PrincipalAxes axes;    // of `coarse`
  double rms_coarse = 0.0;
};

std::unique_ptr<ObjectData> prepare_object(const CloudRef& cloud, const AlignOptions& o);
// The alignment's own options (RecognitionOptions::align, or align()'s).
void check_options(const AlignOptions& o);
TemplateData prepare_template(const Template& tmpl, const AlignOptions& o);
AlignResult align_prepared(const TemplateData& td, const ObjectData& obj, const AlignOptions& o);

}  // namespace recognition_detail
}  // namespace graspxfer
