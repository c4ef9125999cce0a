#include <graspxfer/core/warp.hpp>
#include <graspxfer/registration/registration.hpp>

#include "bind_fields.hpp"

namespace graspxfer::bindings {
namespace {

// The fields every CPD variant shares, as a numpy-style parameter list.
constexpr const char* kCommonDoc = R"doc(
    w : float
        Weight of the uniform outlier component, in [0, 1).
    tol : float
        Stopping tolerance: relative change of the objective ("objective") or absolute change of
        sigma^2 in EM units ("sigma2", pycpd's rule).
    stop : str
        "objective" or "sigma2".
    max_iterations : int
        EM iteration cap.
    normalize : bool
        Run EM on clouds moved to zero mean and unit RMS radius; results are in the caller's units.
    sigma2 : float
        Initial variance in EM units; 0 estimates it from the data.
    num_threads : int
        E-step threads; 0 uses OpenMP's default. Results do not depend on it.
    estep : str
        "auto", "exact" or "truncated" (kernel values below `truncation` skipped).
    truncation : float
        Kernel cut-off of the truncated E-step.
    precision : str
        "single" (default): E-step kernel values in float32 from coordinates rounded relative to a
        local origin, sums in float64; each kernel value within 2e-7 + 3.6e-7 * d^2 / (2 sigma^2)
        relative error (see registration.hpp for the full bound).
        "double": float64 throughout (with estep="exact", the reference arithmetic).
)doc";

}  // namespace

namespace {

// .transform(points) and .jacobian(points) of a class with transform/jacobian on clouds (a Warp,
// a registration's Result), without the GIL.
template <class Cls>
void def_transform_and_jacobian(Cls& cls, const char* transform_doc, const char* jacobian_doc) {
  using T = typename Cls::type;
  cls.def(
         "transform",
         [](const T& w, const py::object& points) {
           const CloudArray a = cloud_array(points, "points");
           py::gil_scoped_release nogil;
           return w.transform(view(a));
         },
         py::arg("points"), transform_doc)
      .def(
          "jacobian",
          [](const T& w, const py::object& points) {
            const CloudArray a = cloud_array(points, "points");
            Matrix3dList J;
            {
              py::gil_scoped_release nogil;
              J = w.jacobian(view(a));
            }
            return to_array(J);
          },
          py::arg("points"), jacobian_doc);
}

// cpd.<name>(source, target, options=None, **overrides): the options object (default Options())
// with the keyword overrides set on a copy, then the registration without the GIL.
template <class Options, class Result>
void def_cpd(py::module_& m, const char* name, Result (*run)(const CloudRef&, const CloudRef&, const Options&),
             const std::string& doc) {
  m.def(
      name,
      [name, run](const py::object& source, const py::object& target, const py::object& options,
                  const py::kwargs& overrides) {
        const Options o = with_overrides<Options>(options, overrides, name);
        const CloudArray s = cloud_array(source, "source"), t = cloud_array(target, "target");
        py::gil_scoped_release nogil;
        return run(view(s), view(t), o);
      },
      py::arg("source"), py::arg("target"), py::arg("options") = py::none(), doc.c_str());
}

void bind_cpd_options(py::module_& m) {
  bind_str_enum<cpd::Stop>(m, "Stop", "When EM stops (options.stop).");
  bind_str_enum<cpd::EStep>(m, "EStep", "How the E-step evaluates the Gaussian mixture (options.estep).");
  bind_str_enum<cpd::Precision>(m, "Precision", "Arithmetic of the E-step's kernel values (options.precision).");
  py::class_<cpd::RigidOptions> ro(m, "RigidOptions", "Options of rigid(); keyword arguments set fields.");
  bind_fields(ro);
  py::class_<cpd::AffineOptions> ao(m, "AffineOptions", "Options of affine(); keyword arguments set fields.");
  bind_fields(ao);
  py::class_<cpd::NonrigidOptions> no(m, "NonrigidOptions", "Options of nonrigid(); keyword arguments set fields.");
  bind_fields(no);
}

void bind_cpd_rigid_affine(py::module_& m) {
  m.def("kernel_isa", &cpd::kernel_isa,
        "The instruction set of the CPD kernels picked for this CPU: 'avx512', 'avx2' or 'generic'.");

  auto warp_of = [](const cpd::Result& r) { return std::const_pointer_cast<Warp>(r.warp); };
  py::class_<cpd::Result> result(m, "Result", "What every CPD registration returns.");
  def_transform_and_jacobian(result, "T(z) for any points (K, 3).", "Analytic dT/dz at any points, (K, 3, 3).");
  result.def_readonly("warped", &cpd::Result::warped, "The source moved onto the target (M, 3).")
      .def_property_readonly("warp", warp_of, "The fitted map, usable on any point.")
      .def_readonly("sigma2", &cpd::Result::sigma2, "Final variance (caller units squared).")
      .def_readonly("iterations", &cpd::Result::iterations)
      .def_readonly("converged", &cpd::Result::converged)
      .def_readonly("objective", &cpd::Result::objective, "Objective after each E-step (EM units).")
      .def_readonly("seconds", &cpd::Result::seconds, "Wall time of the registration.");
  py::class_<cpd::RigidResult, cpd::Result>(m, "RigidResult")
      .def_readonly("scale", &cpd::RigidResult::scale)
      .def_readonly("rotation", &cpd::RigidResult::rotation)
      .def_readonly("translation", &cpd::RigidResult::translation)
      .def_property_readonly("matrix", &cpd::RigidResult::matrix, "T_target_source as a 4x4 similarity.");
  py::class_<cpd::AffineResult, cpd::Result>(m, "AffineResult")
      .def_readonly("B", &cpd::AffineResult::B)
      .def_readonly("translation", &cpd::AffineResult::translation);
  py::class_<cpd::NonrigidResult, cpd::Result>(m, "NonrigidResult")
      .def_readonly("coefficients", &cpd::NonrigidResult::coefficients, "W (M, 3), EM units.")
      .def_readonly("rank", &cpd::NonrigidResult::rank, "Rank of the kernel factor (M when dense).")
      .def_readonly("eigenvalues", &cpd::NonrigidResult::eigenvalues);

  def_cpd(m, "rigid", &cpd::rigid,
          std::string(R"doc(Rigid CPD: rotation, translation and (optionally) a uniform scale.

rigid(source, target, options=None, **overrides): the RigidOptions `options` (default
RigidOptions()) with any of its fields set by keyword, e.g. rigid(X, Y, w=0.1, scale=False).

Parameters
----------
    source, target : (M, 3), (N, 3) arrays
        The source moves onto the target.
    options : RigidOptions, optional
    scale : bool
        Also estimate a uniform scale.)doc") +
              kCommonDoc);
  def_cpd(m, "affine", &cpd::affine,
          std::string(R"doc(Affine CPD.

affine(source, target, options=None, **overrides): the AffineOptions `options` (default
AffineOptions()) with any of its fields set by keyword.

Parameters
----------
    source, target : (M, 3), (N, 3) arrays
        The source moves onto the target.
    options : AffineOptions, optional)doc") +
              kCommonDoc);
}

void bind_cpd_nonrigid(py::module_& m) {
  def_cpd(m, "nonrigid", &cpd::nonrigid,
          std::string(R"doc(Non-rigid CPD (Gaussian kernel of width beta, smoothness lam).

nonrigid(source, target, options=None, **overrides): the NonrigidOptions `options` (default
NonrigidOptions()) with any of its fields set by keyword, e.g. nonrigid(X, Y, beta=3, lam=10).

Parameters
----------
    source, target : (M, 3), (N, 3) arrays
        The source moves onto the target.
    options : NonrigidOptions, optional
    beta : float
        Kernel width (EM units). Paper default 2.
    lam : float
        Smoothness weight lambda. Paper default 50.
    low_rank : bool
        Low-rank kernel (pivoted Cholesky factor, Woodbury solve); False forms the dense
        M x M kernel (exact, O(M^2) memory).
    low_rank_tol : float
        The discarded trace of G is below low_rank_tol * M.
    max_rank : int
        Cap on the rank of the kernel factor.)doc") +
              kCommonDoc);
}

}  // namespace

void bind_registration(py::module_& root) {
  py::class_<Warp, std::shared_ptr<Warp>> warp(root, "Warp", "A smooth map of R^3 onto itself, with its Jacobian.");
  def_transform_and_jacobian(warp, "T(z) for every row of `points` (K, 3) -> (K, 3).",
                             "dT/dz at every row of `points`: (K, 3, 3), entry [k, i, j] = dT_i/dz_j.");
  warp.def_property_readonly("kind", &Warp::kind);

  py::class_<RigidWarp, Warp, std::shared_ptr<RigidWarp>>(root, "RigidWarp", "T(z) = scale * R z + t.")
      .def(py::init<double, const Eigen::Matrix3d&, const Eigen::Vector3d&>(), py::arg("scale"), py::arg("rotation"),
           py::arg("translation"))
      .def_property_readonly("scale", &RigidWarp::scale)
      .def_property_readonly("rotation", &RigidWarp::rotation)
      .def_property_readonly("translation", &RigidWarp::translation)
      .def_property_readonly("matrix", &RigidWarp::matrix);
  py::class_<AffineWarp, Warp, std::shared_ptr<AffineWarp>>(root, "AffineWarp", "T(z) = B z + t.")
      .def(py::init<const Eigen::Matrix3d&, const Eigen::Vector3d&>(), py::arg("B"), py::arg("translation"))
      .def_property_readonly("B", &AffineWarp::B)
      .def_property_readonly("translation", &AffineWarp::translation);
  py::class_<NonrigidWarp, Warp, std::shared_ptr<NonrigidWarp>>(root, "NonrigidWarp",
                                                                "The CPD Gaussian-kernel displacement field.")
      .def_property_readonly("centres", &NonrigidWarp::centres)
      .def_property_readonly("coefficients", &NonrigidWarp::coefficients)
      .def_property_readonly("beta", &NonrigidWarp::beta);
  py::class_<ComposedWarp, Warp, std::shared_ptr<ComposedWarp>>(root, "ComposedWarp", "Stages applied in order.")
      .def_property_readonly("stages", [](const ComposedWarp& c) {
        std::vector<std::shared_ptr<Warp>> out;
        for (const auto& s : c.stages()) out.push_back(std::const_pointer_cast<Warp>(s));
        return out;
      });
  root.def(
      "compose",
      [](std::shared_ptr<Warp> a, std::shared_ptr<Warp> b) { return std::const_pointer_cast<Warp>(compose(a, b)); },
      py::arg("first"), py::arg("second"), "The warp z -> second(first(z)).");

  py::module_ m = root.def_submodule("cpd", "Coherent Point Drift registration.");
  bind_cpd_options(m);
  bind_cpd_rigid_affine(m);
  bind_cpd_nonrigid(m);
}

}  // namespace graspxfer::bindings
