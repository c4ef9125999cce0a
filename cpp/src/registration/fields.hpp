#pragma once
// Private: the field lists, with their ranges, of the options structs of the registration layer (the CPD variants)
// (core/detail/fields.hpp says how they are used).
#include <graspxfer/registration/registration.hpp>

#include <cmath>

#include "core/detail/fields.hpp"

namespace graspxfer::fields {

// The options every CPD variant shares (cpd::Options), listed in each variant's visit().
#define GX_CPD_OPTIONS                                     \
  GX_FIELD(w, below(0, 1));                                \
  GX_FIELD(tol, positive);                                 \
  GX_FIELD(stop);                                          \
  GX_FIELD(max_iterations, at_least(1));                   \
  GX_FIELD(normalize);                                     \
  GX_FIELD(sigma2, non_negative);                          \
  GX_FIELD_AS(num_threads, nullptr, kPython, at_least(0)); \
  GX_FIELD(estep);                                         \
  GX_FIELD(truncation, between(0, 1));                     \
  GX_FIELD(precision)

template <>
struct Fields<cpd::Options> {
  using S = cpd::Options;
  static constexpr const char* name = "Options";
  template <class F>
  static void visit(F&& f) {
    GX_CPD_OPTIONS;
  }
};

template <>
struct Fields<cpd::RigidOptions> {
  using S = cpd::RigidOptions;
  static constexpr const char* name = "RigidOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(scale);
    GX_CPD_OPTIONS;
  }
};

template <>
struct Fields<cpd::AffineOptions> {
  using S = cpd::AffineOptions;
  static constexpr const char* name = "AffineOptions";
  template <class F>
  static void visit(F&& f) {
    GX_CPD_OPTIONS;
  }
};

template <>
struct Fields<cpd::NonrigidOptions> {
  using S = cpd::NonrigidOptions;
  static constexpr const char* name = "NonrigidOptions";
  template <class F>
  static void visit(F&& f) {
    GX_FIELD(beta, positive);
    GX_FIELD_AS(lambda, "lam", kBoth, positive);  // `lambda` is a Python keyword
    GX_FIELD(low_rank);
    GX_FIELD(low_rank_tol, between(0, 1));
    GX_FIELD(max_rank, at_least(1));
    GX_CPD_OPTIONS;
  }
};

#undef GX_CPD_OPTIONS

}  // namespace graspxfer::fields
