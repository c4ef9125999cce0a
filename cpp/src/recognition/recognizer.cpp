// Recognition by the residual D: a Recognizer prepares every template once and, per object,
// aligns the templates (all, or the shortlist, shortlist.hpp) with the alignment of
// alignment.hpp, ranks them and decides whether any explains the object.
//
//
// Why "unknown" is decided on (D - D_sampling) / rms_radius(Y), and why 0.15: two independent
// samplings of one surface do not give D = 0; each term of D is about the other cloud's sampling
// spacing (for Poisson samples, the mean distance to the nearest point of the other cloud equals
// the mean nearest-neighbour spacing within it). Subtracting the measured spacings of T(X) and Y
// leaves the part of D that shape explains, and dividing by the object's size makes it free of
// scale and density. On the built-in synthetic shapes (benchmarks/synthetic.py): a new scan of
// the template's own shape scores < 0.01 at 300 to 3000 points, with or without 1 mm noise; the
// same category with a 20-30 % different aspect ratio 0.03-0.10; a different category 0.11-0.32.
// 0.15 accepted category variants with a margin of 1.5. On real objects a residual is not enough:
// the warp bends a cup onto a bowl or a wrench onto a spatula with a small mean residual, so the
// decision now adds the fractions of the object and of the visible template that the warp leaves
// uncovered (RecognitionOptions::coverage_weight; threshold 0.18, chosen on held-out-split real
// data: benchmarks/eval_open_set.py).
#include "graspxfer/recognition/recognition.hpp"

#include "core/detail/parallel.hpp"
#include "graspxfer/core/visibility.hpp"
#include "graspxfer/recognition/canonical_form.hpp"
#include "graspxfer/recognition/shape_signature.hpp"
#include "recognition/alignment.hpp"
#include "recognition/fields.hpp"
#include "recognition/shortlist.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace graspxfer {

using namespace recognition_detail;

namespace {

// The ranges of RecognitionOptions (its alignment's included), and the one rule a range cannot say.
void check_recognition_options(const RecognitionOptions& options) {
  fields::check_fields(options, "options.");
  if (!(options.max_size_ratio == 0.0 || options.max_size_ratio >= 1.0)) {
    std::ostringstream m;
    m << "options.max_size_ratio: must be 0 (no size check) or a finite ratio >= 1 (got " << options.max_size_ratio
      << ")";
    throw std::invalid_argument(m.str());
  }
}

// The canonical forms are registered rigidly: bending is what they have already taken out.
// MDS lays a form's axes out in order of spread, so its principal axes match by rank (the yaw
// steps and flips still cover two axes of equal spread): a third of the hypotheses, the same
// classification on the demo, partial-view and real-object evaluations.
AlignOptions intrinsic_align_options(const AlignOptions& align) {
  AlignOptions o = align;
  o.nonrigid = false;
  o.match_all_axes = false;
  return o;
}

// Everything recognition derives from one template alone.
struct PreparedTemplate {
  TemplateData data;      // subsamples and principal frame of the cloud
  double diameter = 0.0;  // cloud_diameter
  Template form[2];       // canonical form and its mirror image (cloud only); empty without intrinsic score
  TemplateData form_data[2];
  ShapeSignature shape;            // with shape_weight > 0
  ShortlistDescriptor descriptor;  // with the shortlist on
};

// What recognize() compares an object with, prepared once per call.
struct ObjectSide {
  std::unique_ptr<ObjectData> obj, form;  // the cloud, and its canonical form (with the intrinsic score)
  ShapeSignature shape;                   // with shape_weight > 0
  double diameter = 0.0;
};

// The size check: only templates of about the object's size compete (a fragment is no instance
// of anything).
struct SizeCheck {
  double max_ratio = 0.0;
  bool any = false;  // some template passes
  bool fits(const TemplateScore& s) const { return max_ratio == 0.0 || s.size_ratio <= max_ratio; }
  // Whether `s` takes part in the ranking: aligned, and of the right size unless none is.
  bool eligible(const TemplateScore& s) const { return s.aligned && (!any || fits(s)); }
};

// One score per template: its name, category and size ratio to the object.
SizeCheck init_scores(const TemplateDatabase& db, const std::vector<PreparedTemplate>& templates,
                      double object_diameter, const RecognitionOptions& options, RecognitionResult& res) {
  const double max_size_ratio = options.max_size_ratio;
  const int n = static_cast<int>(templates.size());
  res.scores.resize(static_cast<std::size_t>(n));
  SizeCheck size{max_size_ratio, false};
  for (int k = 0; k < n; ++k) {
    const Template& t = db.at(static_cast<std::size_t>(k));
    TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
    s.template_index = k;
    s.name = t.name;
    s.category = t.category;
    s.min_rigid_coverage = t.min_rigid_coverage >= 0.0 ? t.min_rigid_coverage : options.min_rigid_coverage;
    const double dt = templates[static_cast<std::size_t>(k)].diameter;
    s.size_ratio = (dt > 0.0 && object_diameter > 0.0) ? std::max(dt / object_diameter, object_diameter / dt)
                                                       : std::numeric_limits<double>::infinity();
    size.any = size.any || size.fits(s);
  }
  return size;
}

// The templates to align, ascending: the shortlist_min nearest by descriptor and all within
// shortlist_margin of the nearest; the others are marked not aligned, every score infinite.
std::vector<int> shortlist(const std::vector<PreparedTemplate>& templates, const ShortlistDescriptor& d,
                           const SizeCheck& size, const RecognitionOptions& options, bool use_intrinsic,
                           RecognitionResult& res) {
  const int n = static_cast<int>(templates.size());
  std::vector<int> candidates;
  for (int k = 0; k < n; ++k) {
    TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
    s.descriptor_distance = descriptor_distance(templates[static_cast<std::size_t>(k)].descriptor, d);
    // A template the size check rules out cannot be chosen: it takes no place on the list.
    if (!size.any || size.fits(s)) candidates.push_back(k);
  }
  auto nearer = [&](int a, int b) {
    return res.scores[static_cast<std::size_t>(a)].descriptor_distance <
           res.scores[static_cast<std::size_t>(b)].descriptor_distance;
  };
  std::stable_sort(candidates.begin(), candidates.end(), nearer);
  const double best_d =
      candidates.empty() ? 0.0 : res.scores[static_cast<std::size_t>(candidates[0])].descriptor_distance;
  std::vector<int> listed;
  for (int k : candidates)
    if (static_cast<int>(listed.size()) < options.shortlist_min ||
        res.scores[static_cast<std::size_t>(k)].descriptor_distance <= best_d + options.shortlist_margin)
      listed.push_back(k);
  std::sort(listed.begin(), listed.end());
  std::vector<char> on(static_cast<std::size_t>(n), 0);
  for (int k : listed) on[static_cast<std::size_t>(k)] = 1;
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < n; ++k) {
    if (on[static_cast<std::size_t>(k)]) continue;
    TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
    s.aligned = false;
    s.dissimilarity = s.rigid_dissimilarity = s.score = s.normalized_score = s.ranking = inf;
    s.intrinsic_score = use_intrinsic ? inf : 0.0;
    s.shape_distance = 0.0;
  }
  return listed;
}

// A template's alignment and the scores that follow from it (intrinsic_score and shape_distance
// set before: they do not depend on the alignment).
void set_alignment(TemplateScore& s, AlignResult a, const RecognitionOptions& options, double object_rms) {
  s.alignment = std::move(a);
  s.dissimilarity = s.alignment.dissimilarity;
  s.rigid_dissimilarity = s.alignment.rigid_dissimilarity;
  s.sampling_dissimilarity = s.alignment.sampling_dissimilarity;
  s.strain = s.alignment.strain;
  s.object_coverage = s.alignment.object_coverage;
  s.template_coverage = s.alignment.template_coverage;
  s.rigid_object_coverage = s.alignment.rigid_object_coverage;
  s.rigid_template_coverage = s.alignment.rigid_template_coverage;
  switch (options.criterion) {
    case Criterion::Rigid:
      s.score = s.rigid_dissimilarity;
      break;
    case Criterion::Nonrigid:
      s.score = s.dissimilarity;
      break;
    case Criterion::Deformation:
      s.score = s.dissimilarity + options.align.strain_weight * s.strain * object_rms;
      break;
  }
  s.normalized_score = std::max(0.0, s.score - s.sampling_dissimilarity) / object_rms;
  double ranking = (s.score - s.sampling_dissimilarity) / object_rms;
  if (options.intrinsic_weight > 0.0) ranking = std::min(ranking, options.intrinsic_weight * s.intrinsic_score);
  s.ranking = ranking + options.shape_weight * s.shape_distance;
  s.rigid_sigma2 = s.alignment.rigid_sigma2;
  s.nonrigid_sigma2 = s.alignment.nonrigid_sigma2;
  s.seconds = s.alignment.seconds;
}

// Every listed template: its shape distance, intrinsic score (the canonical forms, both mirror
// images) and alignment, without the extra starts.
void align_listed(const std::vector<PreparedTemplate>& templates, const std::vector<int>& listed,
                  const ObjectSide& object, const RecognitionOptions& options, const AlignOptions& intrinsic_align,
                  RecognitionResult& res) {
  const bool use_intrinsic = options.intrinsic_weight > 0.0;
  const bool use_shape = options.shape_weight > 0.0;
  // The extra starts (AlignOptions::extra_starts) only for the templates that rank first and second.
  AlignOptions first_pass = options.align;
  first_pass.extra_starts = 0;
  detail::parallel_for(static_cast<std::ptrdiff_t>(listed.size()), res.threads, [&](std::ptrdiff_t i) {
    const int k = listed[static_cast<std::size_t>(i)];
    const PreparedTemplate& p = templates[static_cast<std::size_t>(k)];
    TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
    // At the metric radius on both sides, not at the scale the rigid stage found: the scale of a
    // wrong template is not a size to trust, and the kind of surface at a jaw's scale is metric.
    if (use_shape) s.shape_distance = shape_distance(p.shape, object.shape);
    if (use_intrinsic) {
      double best_form = std::numeric_limits<double>::infinity();
      for (int mirror = 0; mirror < 2; ++mirror) {
        const AlignResult a = align_prepared(p.form_data[mirror], *object.form, intrinsic_align);
        const double form_score = (a.rigid_dissimilarity - a.sampling_dissimilarity) / object.form->rms;
        if (form_score < best_form) {
          best_form = form_score;
          s.intrinsic_object_coverage = a.rigid_object_coverage;
          s.intrinsic_template_coverage = a.rigid_template_coverage;
        }
      }
      s.intrinsic_score = best_form;
    }
    set_alignment(s, align_prepared(p.data, *object.obj, first_pass), options, object.obj->rms);
  });
}

// The first two in the ranking, when strained beyond extra_start_strain, aligned again with the
// extra starts.
void redo_with_extra_starts(const std::vector<PreparedTemplate>& templates, const SizeCheck& size,
                            const ObjectSide& object, const RecognitionOptions& options, RecognitionResult& res) {
  const int n = static_cast<int>(templates.size());
  std::vector<int> order;
  for (int k = 0; k < n; ++k)
    if (size.eligible(res.scores[static_cast<std::size_t>(k)])) order.push_back(k);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return res.scores[static_cast<std::size_t>(a)].ranking < res.scores[static_cast<std::size_t>(b)].ranking;
  });
  std::vector<int> redo;
  for (std::size_t j = 0; j < std::min<std::size_t>(2, order.size()); ++j)
    if (res.scores[static_cast<std::size_t>(order[j])].strain > options.align.extra_start_strain)
      redo.push_back(order[j]);
  const int r = static_cast<int>(redo.size());
  detail::parallel_for(r, std::min(r, res.threads), [&](std::ptrdiff_t i) {
    const int k = redo[static_cast<std::size_t>(i)];
    TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
    const double before = s.seconds;
    // The same alignment with the extra starts: its first starts repeat the first pass exactly.
    set_alignment(s, align_prepared(templates[static_cast<std::size_t>(k)].data, *object.obj, options.align), options,
                  object.obj->rms);
    s.seconds += before;
  });
}

// The best-ranked template, and whether the object is known, with the reason when it is not.
void decide(const SizeCheck& size, const RecognitionOptions& options, const CloudRef& cloud, RecognitionResult& res) {
  const int n = static_cast<int>(res.scores.size());
  const bool use_intrinsic = options.intrinsic_weight > 0.0;
  // Ranked by the part of the score sampling does not explain (a template scanned denser than
  // another would otherwise win on its finer spacing alone) plus the shape term.
  int best = -1;
  for (int k = 0; k < n; ++k) {
    const TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
    if ((size.any && !size.fits(s)) || !s.aligned) continue;
    if (best < 0 || s.ranking < res.scores[static_cast<std::size_t>(best)].ranking) best = k;
  }
  // An object is known when some template explains it, extrinsically (a small residual, and the
  // warp leaves little of the object and of the visible template uncovered: coverage_weight) or,
  // bending aside, intrinsically (a small residual of the canonical forms).
  // Only a template whose rigid fit alone covers enough of the object may call it known
  // (RecognitionOptions::min_rigid_coverage); when none does, the score is still the lowest one,
  // for the record.
  res.normalized_score = std::numeric_limits<double>::infinity();
  double uncovered_best = std::numeric_limits<double>::infinity();
  for (auto& s : res.scores) {
    if ((size.any && !size.fits(s)) || !s.aligned) continue;
    s.rigidly_covered = s.rigid_object_coverage >= s.min_rigid_coverage;
    const double cw = options.coverage_weight;
    s.unexplained = s.normalized_score + cw * ((1.0 - s.object_coverage) + (1.0 - s.template_coverage));
    // The canonical forms are sparse (intrinsic_points) and a bent part's form matches the
    // template's only roughly, so their coverage says little (benchmarks/README.md, "Open set"):
    // the intrinsic path decides on its residual alone.
    if (use_intrinsic)
      s.unexplained = std::min(s.unexplained, options.intrinsic_weight * std::max(0.0, s.intrinsic_score));
    if (s.rigidly_covered)
      res.normalized_score = std::min(res.normalized_score, s.unexplained);
    else
      uncovered_best = std::min(uncovered_best, s.unexplained);
  }
  const bool any_covered = std::isfinite(res.normalized_score);
  if (!any_covered) res.normalized_score = uncovered_best;
  // The best-ranked template may not call the object known itself: the best-ranked one that does.
  const TemplateScore* bs = &res.scores[static_cast<std::size_t>(best)];
  if (any_covered && !bs->rigidly_covered && res.normalized_score <= options.unknown_threshold) {
    for (int k = 0; k < n; ++k) {
      const TemplateScore& s = res.scores[static_cast<std::size_t>(k)];
      if ((size.any && !size.fits(s)) || !s.aligned || !s.rigidly_covered || s.unexplained > options.unknown_threshold)
        continue;
      if (!bs->rigidly_covered || s.ranking < bs->ranking) best = k, bs = &s;
    }
  }
  const TemplateScore& b = *bs;
  res.template_index = best;
  res.nearest_category = b.category;
  res.score = b.score;
  res.dissimilarity = b.dissimilarity;
  res.warp = b.alignment.warp;
  res.known = size.any && any_covered && res.normalized_score <= options.unknown_threshold;
  res.category = res.known ? b.category : std::string("unknown");
  if (!size.any) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& s : res.scores) nearest = std::min(nearest, s.size_ratio);
    std::ostringstream m;
    m << "the object (" << cloud.rows() << " points, " << res.object_diameter * 1000.0
      << " mm across) is far from every template's size: the nearest differs by " << nearest << "x > max_size_ratio "
      << options.max_size_ratio << " (a fragment or a part no template covers)";
    res.reason = m.str();
  } else if (!any_covered) {
    std::ostringstream m;
    m << "no template explains it: nearest is '" << b.category << "', whose rigid fit covers "
      << b.rigid_object_coverage << " of the object < min_rigid_coverage " << b.min_rigid_coverage
      << " (the warp had to move the rest; residual " << b.normalized_score << ")";
    res.reason = m.str();
  } else if (!res.known) {
    std::ostringstream m;
    m << "no template explains it: nearest is '" << b.category << "' with unexplained score " << res.normalized_score
      << " > unknown_threshold " << options.unknown_threshold << " (residual " << b.normalized_score
      << ", object coverage " << b.object_coverage << ", template coverage " << b.template_coverage << ")";
    res.reason = m.str();
  }
}

}  // namespace

struct Recognizer::Impl {
  TemplateDatabase database;
  RecognitionOptions options;
  AlignOptions intrinsic_align;
  bool use_shortlist = false;
  // Sized once and never resized: PreparedTemplate points into `database` and into itself.
  std::vector<PreparedTemplate> templates;
};

Recognizer::Recognizer(TemplateDatabase database, RecognitionOptions options) {
  check_recognition_options(options);
  if (database.empty()) throw std::invalid_argument("database: has no templates");
  auto impl = std::make_shared<Impl>();
  impl->database = std::move(database);
  impl->options = options;
  impl->intrinsic_align = intrinsic_align_options(options.align);
  const int n = static_cast<int>(impl->database.size());
  impl->use_shortlist = options.shortlist && n > options.shortlist_min;
  impl->templates.resize(static_cast<std::size_t>(n));
  const bool use_intrinsic = options.intrinsic_weight > 0.0;
  const bool use_shape = options.shape_weight > 0.0;
  const int threads = std::max(1, std::min(n, options.num_threads > 0 ? options.num_threads : omp_get_max_threads()));
  detail::parallel_for(n, threads, [&](std::ptrdiff_t k) {
    const Template& t = impl->database.at(static_cast<std::size_t>(k));
    PreparedTemplate& p = impl->templates[static_cast<std::size_t>(k)];
    p.data = prepare_template(t, options.align);
    p.diameter = cloud_diameter(t.cloud);
    if (use_intrinsic) {
      // MDS fixes a form only up to a reflection: the mirror image is tried too.
      p.form[0].cloud = graspxfer::canonical_form(t.cloud, options.intrinsic_points);
      p.form[1].cloud = p.form[0].cloud;
      p.form[1].cloud.col(2) = -p.form[1].cloud.col(2);
      for (int mirror = 0; mirror < 2; ++mirror)
        p.form_data[mirror] = prepare_template(p.form[mirror], impl->intrinsic_align);
    }
    if (use_shape) p.shape = shape_signature(t.cloud, options.shape_radius);
    if (impl->use_shortlist)
      p.descriptor = shortlist_descriptor(
          t.cloud, use_intrinsic ? p.form[0].cloud : graspxfer::canonical_form(t.cloud, options.intrinsic_points),
          p.diameter);
  });
  impl_ = std::move(impl);
}

const TemplateDatabase& Recognizer::database() const { return impl_->database; }
const RecognitionOptions& Recognizer::options() const { return impl_->options; }
std::size_t Recognizer::size() const { return impl_->templates.size(); }
const Cloud& Recognizer::canonical_form(std::size_t index) const { return impl_->templates.at(index).form[0].cloud; }

RecognitionResult Recognizer::recognize(const CloudRef& cloud) const {
  const auto t0 = Clock::now();
  const Impl& impl = *impl_;
  const RecognitionOptions& options = impl.options;
  check_cloud(cloud, "cloud", kMinObjectPoints);
  check_metres(cloud, "cloud");
  ObjectSide object;
  object.obj = prepare_object(cloud, options.align);
  if (!(object.obj->rms > 1e-9)) throw std::invalid_argument("cloud: all points coincide");
  object.obj->viewpoint = options.viewpoint;
  object.obj->single_view = options.visible_only && is_single_view(cloud, options.viewpoint);
  object.diameter = cloud_diameter(cloud);
  const bool use_intrinsic = options.intrinsic_weight > 0.0;
  if (use_intrinsic) {
    object.form = prepare_object(graspxfer::canonical_form(cloud, options.intrinsic_points), impl.intrinsic_align);
    if (!(object.form->rms > 1e-9)) throw std::invalid_argument("cloud: its canonical form collapses to a point");
  }
  if (options.shape_weight > 0.0) object.shape = shape_signature(cloud, options.shape_radius);

  RecognitionResult res;
  const int n = static_cast<int>(impl.templates.size());
  res.object_rms_radius = object.obj->rms;
  res.object_diameter = object.diameter;
  res.single_view = object.obj->single_view;
  const SizeCheck size = init_scores(impl.database, impl.templates, object.diameter, options, res);

  // The templates to align: all of them, or the shortlist.
  std::vector<int> listed(static_cast<std::size_t>(n));
  std::iota(listed.begin(), listed.end(), 0);
  if (impl.use_shortlist) {
    const auto ts = Clock::now();
    const ShortlistDescriptor d = shortlist_descriptor(
        cloud, use_intrinsic ? object.form->full : graspxfer::canonical_form(cloud, options.intrinsic_points),
        object.diameter);
    listed = shortlist(impl.templates, d, size, options, use_intrinsic, res);
    res.seconds_shortlist = since(ts);
  }
  const int m = static_cast<int>(listed.size());
  res.aligned = m;
  res.threads = std::max(1, std::min(m, options.num_threads > 0 ? options.num_threads : omp_get_max_threads()));
  align_listed(impl.templates, listed, object, options, impl.intrinsic_align, res);
  if (options.align.nonrigid && options.align.extra_starts > 0)
    redo_with_extra_starts(impl.templates, size, object, options, res);
  decide(size, options, cloud, res);
  res.seconds = since(t0);
  return res;
}

std::vector<double> calibrate_rigid_coverage(Template& tmpl, const std::vector<Cloud>& examples,
                                             const RecognitionOptions& options, double margin) {
  if (examples.empty()) throw std::invalid_argument("examples: need at least one example scan of the category");
  if (!(margin >= 0.0 && margin <= 1.0)) {
    std::ostringstream m;
    m << "margin: must be a fraction in [0, 1] (got " << margin << ")";
    throw std::invalid_argument(m.str());
  }
  Template probe = tmpl;
  probe.min_rigid_coverage = -1.0;
  TemplateDatabase db;
  db.add(probe);
  const Recognizer recognizer(std::move(db), options);  // one template: aligned whatever the shortlist
  std::vector<double> coverage;
  coverage.reserve(examples.size());
  for (std::size_t i = 0; i < examples.size(); ++i) {
    RecognitionResult r;
    try {
      r = recognizer.recognize(examples[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("examples[" + std::to_string(i) + "]: " + e.what());
    }
    coverage.push_back(r.scores.at(0).rigid_object_coverage);
  }
  const double least = *std::min_element(coverage.begin(), coverage.end());
  tmpl.min_rigid_coverage = std::clamp(least - margin, 0.0, 1.0);
  return coverage;
}

RecognitionResult recognize(const CloudRef& cloud, const TemplateDatabase& database,
                            const RecognitionOptions& options) {
  // The cloud is checked first, as before the Recognizer existed (the first error a caller sees).
  check_cloud(cloud, "cloud", kMinObjectPoints);
  return Recognizer(database, options).recognize(cloud);
}

}  // namespace graspxfer
