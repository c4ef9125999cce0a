#include <graspxfer/recognition/canonical_form.hpp>
#include <graspxfer/recognition/recognition.hpp>

#include "bind_fields.hpp"

namespace graspxfer::bindings {
namespace {

std::shared_ptr<Warp> mutable_warp(const WarpPtr& w) { return std::const_pointer_cast<Warp>(w); }

}  // namespace

namespace {

void bind_alignment_types(py::module_& m) {
  py::class_<AlignOptions> ao(m, "AlignOptions", "Options of align(); keyword arguments set fields.");
  bind_fields(ao);

  bind_enum<Criterion>(m, "Criterion", "Which residual ranks the templates.")
      // the lower-case names of earlier releases, kept as aliases
      .value("deformation", Criterion::Deformation)
      .value("rigid", Criterion::Rigid)
      .value("nonrigid", Criterion::Nonrigid);

  py::class_<RecognitionOptions> ro(m, "RecognitionOptions", "Options of recognize(); keyword arguments set fields.");
  bind_fields(ro);

  py::class_<AlignResult>(m, "AlignResult", "The alignment of one template onto an object.")
      .def_property_readonly(
          "warp", [](const AlignResult& r) { return mutable_warp(r.warp); },
          "Template frame -> object frame (rigid then non-rigid).")
      .def_property_readonly(
          "rigid", [](const AlignResult& r) { return std::const_pointer_cast<RigidWarp>(r.rigid); },
          "The rigid stage (scale, rotation, translation).")
      .def_property_readonly(
          "nonrigid", [](const AlignResult& r) { return mutable_warp(r.nonrigid); },
          "The non-rigid stage alone, or None.")
      .def_readonly("dissimilarity", &AlignResult::dissimilarity, "D of the final warp, metres.")
      .def_readonly("rigid_dissimilarity", &AlignResult::rigid_dissimilarity, "D after the rigid stage, metres.")
      .def_readonly("sampling_dissimilarity", &AlignResult::sampling_dissimilarity,
                    "Spacing of T(X) + spacing of Y: the D that sampling alone explains, metres.")
      .def_readonly("rigid_sigma2", &AlignResult::rigid_sigma2)
      .def_readonly("nonrigid_sigma2", &AlignResult::nonrigid_sigma2)
      .def_readonly("strain", &AlignResult::strain, "RMS Hencky strain of the non-rigid stage (0 = isometric).")
      .def_readonly("nonrigid_start", &AlignResult::nonrigid_start,
                    "Rigid fit (0 = best) the non-rigid stage started from.")
      .def_readonly("object_coverage", &AlignResult::object_coverage,
                    "Fraction of the object's points within coverage_radius of the warped template.")
      .def_readonly("template_coverage", &AlignResult::template_coverage,
                    "Fraction of the (visible) warped template's points within coverage_radius of the object.")
      .def_readonly("coverage_radius", &AlignResult::coverage_radius,
                    "Radius of the coverages, m (= sampling_dissimilarity).")
      .def_readonly("rigid_object_coverage", &AlignResult::rigid_object_coverage,
                    "object_coverage of the rigid stage alone.")
      .def_readonly("rigid_template_coverage", &AlignResult::rigid_template_coverage,
                    "template_coverage of the rigid stage alone.")
      .def_readonly("hypotheses", &AlignResult::hypotheses)
      .def_readonly("hypothesis", &AlignResult::hypothesis)
      .def_readonly("rigid_iterations", &AlignResult::rigid_iterations)
      .def_readonly("nonrigid_iterations", &AlignResult::nonrigid_iterations)
      .def_readonly("seconds_coarse", &AlignResult::seconds_coarse)
      .def_readonly("seconds_fine", &AlignResult::seconds_fine)
      .def_readonly("seconds_nonrigid", &AlignResult::seconds_nonrigid)
      .def_readonly("seconds_score", &AlignResult::seconds_score)
      .def_readonly("seconds", &AlignResult::seconds);
}

void bind_align(py::module_& m) {
  py::class_<TemplateScore>(m, "TemplateScore", "One template's score against the object.")
      .def_readonly("template_index", &TemplateScore::template_index)
      .def_readonly("name", &TemplateScore::name)
      .def_readonly("category", &TemplateScore::category)
      .def_readonly("dissimilarity", &TemplateScore::dissimilarity, "D of the composed warp (eq. 17-18), metres.")
      .def_readonly("rigid_dissimilarity", &TemplateScore::rigid_dissimilarity, "D after the rigid stage, metres.")
      .def_readonly("sampling_dissimilarity", &TemplateScore::sampling_dissimilarity,
                    "The part of D that sampling explains (spacing of rigid(X) + spacing of Y), metres.")
      .def_readonly("score", &TemplateScore::score, "The D the criterion ranks by, metres.")
      .def_readonly("normalized_score", &TemplateScore::normalized_score,
                    "max(0, score - sampling_dissimilarity) / rms_radius(object).")
      .def_readonly("shape_distance", &TemplateScore::shape_distance,
                    "Distance of the template's and the object's shape signatures, [0, 1].")
      .def_readonly("intrinsic_score", &TemplateScore::intrinsic_score,
                    "(D - D_sampling) / rms_radius of the canonical forms registered rigidly (0 when not computed).")
      .def_readonly("ranking", &TemplateScore::ranking,
                    "What templates are ranked by (lower is better): min((score - sampling_dissimilarity) / "
                    "rms_radius(object), intrinsic_weight * intrinsic_score) + shape_weight * shape_distance.")
      .def_readonly("rigid_sigma2", &TemplateScore::rigid_sigma2)
      .def_readonly("nonrigid_sigma2", &TemplateScore::nonrigid_sigma2)
      .def_readonly("strain", &TemplateScore::strain, "RMS Hencky strain of the non-rigid stage (0 = isometric).")
      .def_readonly("object_coverage", &TemplateScore::object_coverage,
                    "Fraction of the object the warped template explains (AlignResult.object_coverage).")
      .def_readonly("template_coverage", &TemplateScore::template_coverage,
                    "Fraction of the (visible) warped template the object supports (AlignResult.template_coverage).")
      .def_readonly("rigid_object_coverage", &TemplateScore::rigid_object_coverage,
                    "object_coverage of the rigid stage alone.")
      .def_readonly("rigid_template_coverage", &TemplateScore::rigid_template_coverage,
                    "template_coverage of the rigid stage alone.")
      .def_readonly("intrinsic_object_coverage", &TemplateScore::intrinsic_object_coverage,
                    "object_coverage of the canonical forms' fit (0 when not computed).")
      .def_readonly("intrinsic_template_coverage", &TemplateScore::intrinsic_template_coverage,
                    "template_coverage of the canonical forms' fit (0 when not computed).")
      .def_readonly("unexplained", &TemplateScore::unexplained,
                    "What 'unknown' is decided on: residual + coverage_weight * unexplained fractions, best of warp "
                    "and canonical forms (inf when not aligned).")
      .def_readonly("min_rigid_coverage", &TemplateScore::min_rigid_coverage,
                    "The floor rigid_object_coverage had to reach for this template to call the object known "
                    "(the template's own, else RecognitionOptions.min_rigid_coverage).")
      .def_readonly("rigidly_covered", &TemplateScore::rigidly_covered,
                    "rigid_object_coverage >= min_rigid_coverage: only such a template may call the object known.")
      .def_readonly("size_ratio", &TemplateScore::size_ratio,
                    "max(d_t / d_o, d_o / d_t) of the template's and the object's diameters.")
      .def_readonly("aligned", &TemplateScore::aligned,
                    "Whether the template was aligned; one the shortlist left out has its scores and ranking at inf.")
      .def_readonly("descriptor_distance", &TemplateScore::descriptor_distance,
                    "Shortlist descriptor distance of template and object, >= 0 (0 when not computed).")
      .def_readonly("seconds", &TemplateScore::seconds)
      .def_readonly("alignment", &TemplateScore::alignment)
      .def("__repr__", [](const TemplateScore& s) {
        return "TemplateScore('" + s.name + "', '" + s.category + "', score=" + std::to_string(s.score) + ")";
      });

  py::class_<RecognitionResult>(m, "RecognitionResult", "What recognize() returns.")
      .def_readonly("known", &RecognitionResult::known, "Some template's normalized score is within the threshold.")
      .def_readonly("category", &RecognitionResult::category, "Best template's category, or 'unknown'.")
      .def_readonly("nearest_category", &RecognitionResult::nearest_category)
      .def_readonly("template_index", &RecognitionResult::template_index, "Index of the best template.")
      .def_property_readonly(
          "template", [](const RecognitionResult& r) { return r.template_index; }, "Alias of template_index.")
      .def_readonly("score", &RecognitionResult::score, "Best template's score (the criterion's D), metres.")
      .def_readonly("normalized_score", &RecognitionResult::normalized_score,
                    "Lowest over the templates of normalized_score and intrinsic_weight * max(0, intrinsic_score) "
                    "(compared with unknown_threshold).")
      .def_readonly("dissimilarity", &RecognitionResult::dissimilarity,
                    "Best template's D of the composed warp, metres.")
      .def_property_readonly(
          "warp", [](const RecognitionResult& r) { return mutable_warp(r.warp); }, "Best template -> object.")
      .def_readonly("scores", &RecognitionResult::scores, "One TemplateScore per template, database order.")
      .def_readonly("object_rms_radius", &RecognitionResult::object_rms_radius)
      .def_readonly("object_diameter", &RecognitionResult::object_diameter, "cloud_diameter of the object, m.")
      .def_readonly("single_view", &RecognitionResult::single_view, "The cloud was scored as one camera view.")
      .def_readonly("reason", &RecognitionResult::reason, "Why the object is unknown (empty when known).")
      .def_readonly("threads", &RecognitionResult::threads)
      .def_readonly("aligned", &RecognitionResult::aligned, "Templates aligned in full (all without a shortlist).")
      .def_readonly("seconds_shortlist", &RecognitionResult::seconds_shortlist,
                    "Time of the shortlist: the object's descriptor and the ranking of the templates.")
      .def_readonly("seconds", &RecognitionResult::seconds)
      .def("__repr__", [](const RecognitionResult& r) {
        return "RecognitionResult(category='" + r.category + "', template_index=" + std::to_string(r.template_index) +
               ", score=" + std::to_string(r.score) + ")";
      });

  m.def(
      "align",
      [](const Template& tmpl, const py::object& object, const AlignOptions& options) {
        const CloudArray a = cloud_array(object, "object");
        py::gil_scoped_release nogil;
        return align(tmpl, view(a), options);
      },
      py::arg("template"), py::arg("object"), py::arg("options") = AlignOptions{},
      "Aligns a template onto an object cloud (N, 3): rigid hypotheses, rigid CPD with scale, non-rigid CPD.");
}

void bind_recognizer(py::module_& m) {
  m.def(
      "recognize",
      [](const py::object& cloud, const TemplateDatabase& database, const RecognitionOptions& options) {
        const CloudArray a = cloud_array(cloud, "cloud");
        py::gil_scoped_release nogil;
        return recognize(view(a), database, options);
      },
      py::arg("cloud"), py::arg("database"), py::arg("options") = RecognitionOptions{},
      R"doc(Recognises an object cloud against every template of a database (in parallel).

Parameters
----------
cloud : (N, 3) array
    The object, metres (N >= 10).
database : TemplateDatabase
options : RecognitionOptions, optional

Returns
-------
RecognitionResult
    .category ("unknown" above the threshold), .scores (every template's D, residuals, timings),
    .warp (best template -> object), .template_index.)doc");
  m.def(
      "calibrate_rigid_coverage",
      [](Template& tmpl, const py::sequence& examples, const RecognitionOptions& options, double margin) {
        std::vector<Cloud> clouds;
        clouds.reserve(static_cast<std::size_t>(py::len(examples)));
        for (std::size_t i = 0; i < static_cast<std::size_t>(py::len(examples)); ++i)
          clouds.push_back(view(cloud_array(examples[i], ("examples[" + std::to_string(i) + "]").c_str())));
        py::gil_scoped_release nogil;
        return calibrate_rigid_coverage(tmpl, clouds, options, margin);
      },
      py::arg("template"), py::arg("examples"), py::arg("options") = RecognitionOptions{}, py::arg("margin") = 0.1,
      R"doc(Sets template.min_rigid_coverage from example scans of its category.

The floor is the least rigid_object_coverage of the template's fit to any example, less
`margin`, clamped to [0, 1]: a category that bends or articulates (cables, toys with joints)
gets a low floor and keeps its bent parts known; a rigid one keeps a high floor and calls more
foreign shapes unknown. Without calibration RecognitionOptions.min_rigid_coverage applies.

Parameters
----------
template : Template
    Changed in place (add it to the database afterwards).
examples : list of (N, 3) arrays
    Other parts of the category, seen as the cell sees them (one view or whole), metres.
options : RecognitionOptions, optional
    The recognition options the cell uses.
margin : float, optional

Returns
-------
list of float
    Each example's rigid_object_coverage.)doc");
  py::class_<Recognizer>(m, "Recognizer",
                         "Recognition against one database with one set of options, prepared once (every template's "
                         "subsamples, principal frame, canonical form, signatures, shortlist descriptor). Immutable: "
                         "recognize() may run in several threads at once.")
      .def(py::init([](const TemplateDatabase& database, const RecognitionOptions& options) {
             TemplateDatabase copy = database;
             py::gil_scoped_release nogil;
             return Recognizer(std::move(copy), options);
           }),
           py::arg("database"), py::arg("options") = RecognitionOptions{},
           "Prepares every template of `database` (a copy) for `options` (ValueError: empty database, bad options).")
      .def(
          "recognize",
          [](const Recognizer& r, const py::object& cloud) {
            const CloudArray a = cloud_array(cloud, "cloud");
            py::gil_scoped_release nogil;
            return r.recognize(view(a));
          },
          py::arg("cloud"),
          "Recognises an object cloud (N, 3), metres; the same result as graspxfer.recognition.recognize.")
      .def_property_readonly(
          "database", [](const Recognizer& r) { return r.database(); }, "The templates (a copy).")
      .def_property_readonly(
          "options", [](const Recognizer& r) { return r.options(); },
          "The options it was prepared for (a copy: a Recognizer does not change).")
      .def(
          "canonical_form",
          [](const Recognizer& r, std::size_t index) {
            if (index >= r.size()) throw py::index_error("template index out of range");
            return r.canonical_form(index);
          },
          py::arg("index"),
          "Template `index`'s canonical form (options.intrinsic_points points) as the intrinsic score uses it; "
          "empty when intrinsic_weight is 0.")
      .def("__len__", &Recognizer::size)
      .def("__repr__", [](const Recognizer& r) { return "Recognizer(" + std::to_string(r.size()) + " templates)"; });

  m.def(
      "cloud_diameter", [](const py::object& cloud) { return cloud_diameter(view(cloud_array(cloud, "cloud"))); },
      py::arg("cloud"), "The largest distance between two points of the cloud (two farthest-point sweeps), m.");
}

void bind_shape_signatures(py::module_& m) {
  m.def(
      "dissimilarity",
      [](const py::object& A, const py::object& B) {
        const CloudArray a = cloud_array(A, "A"), b = cloud_array(B, "B");
        py::gil_scoped_release nogil;
        return dissimilarity(view(a), view(b));
      },
      py::arg("A"), py::arg("B"), "D = d(A, B) + d(B, A), d the mean nearest-neighbour distance (metres).");

  py::class_<ShapeSignature>(m, "ShapeSignature",
                             "Quantile functions of local linearity, planarity and scattering of a cloud.")
      .def_property_readonly(
          "quantiles", [](const ShapeSignature& s) -> Eigen::MatrixXd { return s.quantiles; },
          "(64, 3): quantiles at levels (i + 0.5) / 64 of linearity, planarity, scattering.")
      .def_readonly("radius", &ShapeSignature::radius, "Neighbourhood radius used, metres.")
      .def_readonly("points", &ShapeSignature::points, "Points with enough neighbours (0: empty).")
      .def("__repr__", [](const ShapeSignature& s) {
        return "ShapeSignature(points=" + std::to_string(s.points) + ", radius=" + std::to_string(s.radius) + ")";
      });
  m.def(
      "shape_signature",
      [](const py::object& cloud, double radius) {
        const CloudArray a = cloud_array(cloud, "cloud");
        py::gil_scoped_release nogil;
        return shape_signature(view(a), radius);
      },
      py::arg("cloud"), py::arg("radius") = 0.02,
      "Local-shape distributions of a cloud (N >= 10, metres), free of pose, bending and articulation; "
      "radius (metres) is raised to 3 point spacings on sparse clouds.");
  m.def(
      "geodesic_distances",
      [](const py::object& points, int neighbours) {
        const CloudArray a = cloud_array(points, "points");
        py::gil_scoped_release nogil;
        return Eigen::MatrixXd(geodesic_distances(view(a), neighbours));
      },
      py::arg("points"), py::arg("neighbours") = 8,
      "Geodesic distances (M x M, metres) along the k-nearest-neighbour graph joined by the minimum spanning tree.");
  m.def(
      "canonical_form",
      [](const py::object& cloud, int points, int neighbours) {
        const CloudArray a = cloud_array(cloud, "cloud");
        py::gil_scoped_release nogil;
        return Cloud(canonical_form(view(a), points, neighbours));
      },
      py::arg("cloud"), py::arg("points") = 300, py::arg("neighbours") = 8,
      "Bending-invariant canonical form: classical MDS of the geodesic distances of a farthest-point subsample.");
  m.def("shape_distance", &shape_distance, py::arg("a"), py::arg("b"),
        "Mean 1-D Wasserstein distance of the three local-shape distributions, in [0, 1] (0 if either is empty).");
}

}  // namespace

void bind_recognition(py::module_& root) {
  py::module_ m = root.def_submodule(
      "recognition", "Category recognition by the CPD registration residual, and its shape signatures.");
  bind_alignment_types(m);
  bind_align(m);
  bind_recognizer(m);
  bind_shape_signatures(m);
}

}  // namespace graspxfer::bindings
