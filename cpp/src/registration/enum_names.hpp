#pragma once
// Private: the name tables of the registration layer's enums (core/detail/enum_names.hpp).
#include <graspxfer/registration/registration.hpp>

#include "core/detail/enum_names.hpp"

namespace graspxfer::enums {

template <>
struct Names<cpd::EStep> {
  static constexpr Name<cpd::EStep> values[] = {
      {cpd::EStep::Auto, "auto", "truncated once the cut-off radius is below a third of the cloud's extent"},
      {cpd::EStep::Exact, "exact", "every kernel value"},
      {cpd::EStep::Truncated, "truncated", "kernel values below `truncation` skipped"},
  };
};

template <>
struct Names<cpd::Precision> {
  static constexpr Name<cpd::Precision> values[] = {
      {cpd::Precision::Double, "double", "float64 throughout"},
      {cpd::Precision::Single, "single", "kernel values in float32, sums in float64 (registration.hpp's bound)"},
  };
};

template <>
struct Names<cpd::Stop> {
  static constexpr Name<cpd::Stop> values[] = {
      {cpd::Stop::Objective, "objective", "relative change of the objective (Myronenko's rule)"},
      {cpd::Stop::Sigma2, "sigma2", "absolute change of sigma^2 in EM units (pycpd's rule)"},
  };
};

}  // namespace graspxfer::enums
