// Orientation search of eq. 21 about the grasp axis, with IK as a callback.
#include "graspxfer/grasping/orientation_search.hpp"
#include "grasping/enum_names.hpp"
#include "grasping/fields.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace graspxfer {
namespace {

void check_options(const OrientationSearchOptions& o) {
  fields::check_fields(o, "options.");
  check_pose(o.T_grasp_tcp.matrix(), "options.T_grasp_tcp");
}

// Whether the gripper's approach (its +z, in the base frame) is within the cell's limits.
bool within_approach_limits(const Eigen::Vector3d& approach, const OrientationSearchOptions& o) {
  const double n = o.approach_cone_axis.norm();
  if (n > 0.0 && o.approach_cone_angle < M_PI) {
    const double c = std::clamp(approach.dot(o.approach_cone_axis) / n, -1.0, 1.0);
    if (std::acos(c) > o.approach_cone_angle + 1e-12) return false;
  }
  // The approach starts behind the grasp (along -z): its elevation above the xy plane, seen from the grasp.
  if (o.min_approach_elevation > -M_PI / 2 &&
      std::asin(std::clamp(-approach.z(), -1.0, 1.0)) < o.min_approach_elevation - 1e-12)
    return false;
  return true;
}

std::string infeasible_reason(const CandidateReport& c, bool with_scene) {
  std::ostringstream msg;
  msg << c.samples_evaluated << " orientations, none feasible: ";
  if (c.outside_limits) msg << c.outside_limits << " outside the approach limits, ";
  if (with_scene) {
    msg << c.collisions << " in collision";
    if (c.approach_collisions) msg << " (" << c.approach_collisions << " only on the approach)";
    msg << ", " << c.backed_off << " freed by backing off, ";
  }
  msg << c.ik_failures << " unreachable (IK failed)";
  if (c.arm_collisions) msg << ", " << c.arm_collisions << " blocked for the arm (first: " << c.arm_reason << ")";
  return msg.str();
}

// Approach-depth search: backoffs 0, step, 2 step, ... up to what keeps the fingertips reaching
// min_tip_reach past the grasp centre (the last step shortened to land on that limit).
std::vector<double> backoff_steps(const CollisionScene* scene, const OrientationSearchOptions& o) {
  std::vector<double> backoffs{0.0};
  if (scene && o.backoff_step > 0.0) {
    const double limit = scene->gripper().finger_tip - o.min_tip_reach;
    for (int k = 1; k * o.backoff_step < limit + 1e-12 && k <= 1000; ++k) backoffs.push_back(k * o.backoff_step);
    if (limit > backoffs.back() + 1e-9 && backoffs.size() <= 1000) backoffs.push_back(limit);
  }
  return backoffs;
}

// The sample's gripper against the scene: drawn back along its approach by the first backoff that
// frees it (the pads still covering min_pad_cover of the part), then its straight approach checked.
// `first` > 0 starts at that backoff (the ones before it are known to collide).
void clear_by_backing_off(OrientationSample& smp, const Grasp& g, const std::vector<double>& backoffs,
                          const CollisionScene& scene, const OrientationSearchOptions& o, std::size_t first = 0) {
  const Eigen::Isometry3d T0 = smp.T_object_grasp;
  const double tip = scene.gripper().finger_tip;
  double limit = std::numeric_limits<double>::infinity();  // of the backoff, set when first needed
  smp.collides = first > 0;                                // as the known steps left it (at the grasp, T0)
  for (std::size_t k = first; k < backoffs.size(); ++k) {
    double d = backoffs[k];
    if (d > 0.0 && std::isinf(limit)) {
      limit = tip - o.min_tip_reach;
      if (o.min_pad_cover > 0.0) {
        // The part between the pads, within what the unbacked fingers reach ([tip - length, tip]).
        const Eigen::Vector2d span = scene.pad_span(T0, g.width);
        const double lo = std::max(span(0), tip - scene.gripper().finger_length), hi = std::min(span(1), tip);
        // Backed off by d the pads cover [lo, tip - d]: keep tip - d - lo >= cover (hi - lo).
        if (lo < hi) limit = std::min(limit, tip - lo - o.min_pad_cover * (hi - lo));
      }
    }
    bool last = false;
    if (d > limit + 1e-12) {  // the pads would no longer cover the part: one last step onto the limit
      if (backoffs[k - 1] >= limit - 1e-9) break;
      d = limit;
      last = true;
    }
    smp.backoff = d;
    smp.T_object_grasp = T0 * Eigen::Translation3d(0.0, 0.0, -d);
    smp.collides = scene.collides(smp.T_object_grasp, g.width);
    if (!smp.collides || last) break;
  }
  if (!smp.collides && o.approach_distance > 0.0 && scene.collides(smp.T_object_grasp, g.width, o.approach_distance)) {
    smp.collides = true;
    smp.approach_blocked = true;
  }
}

// One candidate's orientation samples in order of deviation, until the first feasible one (all of
// them when exhaustive): approach limits, collision (backing off), IK, the arm. Fills rep; returns
// the joints of its cheapest feasible sample.
//
// `at_full_depth`: the same candidate's infeasible search without backing off (prefer_full_depth's
// first pass, every sample evaluated). A sample that did not collide at the grasp there gives the
// same result again (backing off starts only from a collision) and is taken from it; one that did
// is backed off from the first step on: no collision query or IK call is repeated.
std::optional<Eigen::VectorXd> search_candidate(const Grasp& g, CandidateReport& rep,
                                                const std::vector<double>& backoffs,
                                                const Eigen::Isometry3d& T_base_object, const IkFunction& ik,
                                                const CollisionScene* scene, const OrientationSearchOptions& o,
                                                const ArmCheckFunction& arm, int& ik_calls,
                                                const CandidateReport* at_full_depth = nullptr) {
  rep.samples = orientation_samples(g, o);
  double best_cost = std::numeric_limits<double>::infinity();
  std::optional<Eigen::VectorXd> best_joints;
  for (std::size_t s = 0; s < rep.samples.size(); ++s) {
    OrientationSample& smp = rep.samples[s];
    const OrientationSample* known =
        at_full_depth && s < at_full_depth->samples.size() ? &at_full_depth->samples[s] : nullptr;
    const bool collided_at_grasp = known && known->evaluated && known->collides && !known->approach_blocked;
    if (known && known->evaluated && !collided_at_grasp) {
      smp = *known;  // infeasible as it was; counted below as if evaluated again
      ++rep.samples_evaluated;
      if (smp.outside_limits) ++rep.outside_limits;
      rep.collisions += smp.collides;
      rep.approach_collisions += smp.approach_blocked;
      rep.ik_failures += smp.ik_tried && !smp.ik_ok;
      if (smp.arm_blocked && !rep.arm_collisions++) rep.arm_reason = at_full_depth->arm_reason;
      if (smp.cost < best_cost) {
        best_cost = smp.cost;
        rep.best_sample = static_cast<int>(s);
      }
      continue;
    }
    smp.evaluated = true;
    ++rep.samples_evaluated;
    if (!within_approach_limits((T_base_object.linear() * smp.T_object_grasp.linear()).col(2), o)) {
      smp.outside_limits = true;
      ++rep.outside_limits;
      smp.cost = smp.deviation + o.infeasible_cost;
      if (smp.cost < best_cost) {
        best_cost = smp.cost;
        rep.best_sample = static_cast<int>(s);
      }
      continue;
    }
    if (scene) {
      clear_by_backing_off(smp, g, backoffs, *scene, o, collided_at_grasp ? 1 : 0);
      rep.collisions += smp.collides;
      rep.approach_collisions += smp.approach_blocked;
      rep.backed_off += !smp.collides && smp.backoff > 0.0;
    }
    std::optional<Eigen::VectorXd> q;
    if (!smp.collides || o.exhaustive) {
      const Eigen::Isometry3d T_base_tcp = T_base_object * smp.T_object_grasp * o.T_grasp_tcp;
      q = ik(T_base_tcp);
      ++ik_calls;
      smp.ik_tried = true;
      smp.ik_ok = q.has_value();
      rep.ik_failures += !smp.ik_ok;
      if (smp.ik_ok && !smp.collides && arm) {
        std::string why = arm(*q, T_base_tcp);
        if (!why.empty()) {
          smp.arm_blocked = true;
          if (!rep.arm_collisions++) rep.arm_reason = std::move(why);
        }
      }
    }
    // An untried IK (the sample collides) is not counted against it: C is already added once.
    // A sample the arm cannot execute costs as one whose IK failed.
    smp.cost = smp.deviation + o.infeasible_cost * (smp.collides ? 1.0 : 0.0) +
               o.infeasible_cost * ((smp.ik_tried && (!smp.ik_ok || smp.arm_blocked)) ? 1.0 : 0.0);
    const bool feasible = !smp.collides && smp.ik_ok && !smp.arm_blocked;
    if (smp.cost < best_cost) {
      best_cost = smp.cost;
      rep.best_sample = static_cast<int>(s);
      if (feasible) best_joints = q;
    }
    if (feasible && !rep.feasible) {
      rep.feasible = true;
      if (!o.exhaustive) break;  // later samples deviate more: none can cost less
    }
  }
  return best_joints;
}

// The result of the search when candidate idx (its report rep) has a feasible orientation.
void accept(OrientationSearchResult& res, const CandidateReport& rep, int idx, const Grasp& g,
            const Eigen::VectorXd& joints, const Eigen::Isometry3d& T_base_object, const OrientationSearchOptions& o) {
  const OrientationSample& b = rep.samples[static_cast<std::size_t>(rep.best_sample)];
  res.status = OrientationSearchStatus::Ok;
  res.candidate = idx;
  res.grasp = g;
  res.grasp.pose = b.T_object_grasp;
  res.T_base_grasp = T_base_object * b.T_object_grasp;
  res.T_base_tcp = res.T_base_grasp * o.T_grasp_tcp;
  res.joints = joints;
  res.angle = b.angle;
  res.flipped = b.flipped;
  res.backoff = b.backoff;
  res.deviation = b.deviation;
  res.cost = b.cost;
  std::ostringstream msg;
  msg << "candidate " << idx << " (quality " << rep.quality << ") turned by " << b.angle * 180.0 / M_PI
      << " deg about its grasp axis" << (b.flipped ? ", flipped" : "");
  if (b.backoff > 0.0) msg << ", backed off " << b.backoff * 1000.0 << " mm along its approach";
  msg << "; " << res.candidates.size() << " candidate(s) before it";
  res.message = msg.str();
}

OrientationSearchResult search(const std::vector<Grasp>& candidates, const std::vector<double>& qualities,
                               const std::vector<std::string>& skip_reasons, const Eigen::Isometry3d& T_base_object,
                               const IkFunction& ik, const CollisionScene* scene, const OrientationSearchOptions& o,
                               const ArmCheckFunction& arm) {
  const auto t0 = std::chrono::steady_clock::now();
  check_options(o);
  if (!ik) throw std::invalid_argument("ik: no IK function given");
  if (qualities.size() != candidates.size()) {
    std::ostringstream msg;
    msg << "qualities: expected one per candidate (" << candidates.size() << "), got " << qualities.size();
    throw std::invalid_argument(msg.str());
  }
  check_pose(T_base_object.matrix(), "T_base_object");
  for (std::size_t i = 0; i < candidates.size(); ++i)
    check_grasp(candidates[i], ("candidates[" + std::to_string(i) + "]").c_str());
  const std::vector<double> backoffs = backoff_steps(scene, o);

  std::vector<int> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  // Best quality first; NaN counts as the worst.
  auto key = [&](int i) {
    const double q = qualities[static_cast<std::size_t>(i)];
    return std::isnan(q) ? -std::numeric_limits<double>::infinity() : q;
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return key(a) > key(b); });

  OrientationSearchResult res;
  int searched = 0, skipped = 0;
  for (int idx : order) {
    CandidateReport rep;
    rep.index = idx;
    rep.quality = qualities[static_cast<std::size_t>(idx)];
    if (o.skip_negative_quality && !(rep.quality >= 0.0)) {
      rep.skipped = true;
      std::ostringstream msg;
      msg << "skipped: quality " << rep.quality << " < 0";
      if (!skip_reasons.empty() && !skip_reasons[static_cast<std::size_t>(idx)].empty())
        msg << " (" << skip_reasons[static_cast<std::size_t>(idx)] << ")";
      rep.reason = msg.str();
      res.candidates.push_back(std::move(rep));
      ++skipped;
      continue;
    }
    if (o.max_candidates > 0 && searched >= o.max_candidates) {
      rep.skipped = true;
      rep.reason = "skipped: max_candidates (" + std::to_string(o.max_candidates) + ") already searched";
      res.candidates.push_back(std::move(rep));
      ++skipped;
      continue;
    }
    ++searched;
    const Grasp& g = candidates[static_cast<std::size_t>(idx)];
    std::optional<Eigen::VectorXd> joints;
    if (o.prefer_full_depth && backoffs.size() > 1) {
      // Every orientation at the grasp's own depth first; backing off only when none is feasible.
      CandidateReport full = rep;
      joints = search_candidate(g, full, {0.0}, T_base_object, ik, scene, o, arm, res.ik_calls);
      if (full.feasible)
        rep = std::move(full);
      else
        joints = search_candidate(g, rep, backoffs, T_base_object, ik, scene, o, arm, res.ik_calls, &full);
    } else {
      joints = search_candidate(g, rep, backoffs, T_base_object, ik, scene, o, arm, res.ik_calls);
    }
    if (rep.feasible) {
      accept(res, rep, idx, g, *joints, T_base_object, o);
      res.candidates.push_back(std::move(rep));
      break;
    }
    rep.reason = infeasible_reason(rep, scene != nullptr);
    res.candidates.push_back(std::move(rep));
  }
  if (res.status != OrientationSearchStatus::Ok) {
    std::ostringstream msg;
    if (searched == 0) {
      res.status = OrientationSearchStatus::NoCandidates;
      msg << "no candidate to search (" << candidates.size() << " given, " << skipped << " skipped)";
    } else {
      res.status = OrientationSearchStatus::NoneFeasible;
      msg << "no feasible orientation for any of the " << searched << " searched candidate(s) (" << skipped
          << " skipped); see candidates[].reason";
    }
    res.message = msg.str();
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace

const char* to_string(OrientationSearchStatus status) { return enums::name_of(status); }

std::vector<OrientationSample> orientation_samples(const Grasp& grasp, const OrientationSearchOptions& options) {
  check_options(options);
  const Eigen::Quaterniond q0(grasp.pose.linear());
  std::vector<OrientationSample> out;
  for (int flip = 0; flip < (options.include_flipped ? 2 : 1); ++flip) {
    for (int i = 0; i < options.num_rotations; ++i) {
      OrientationSample s;
      s.angle = 2.0 * M_PI * i / options.num_rotations;
      if (s.angle > M_PI + 1e-12) s.angle -= 2.0 * M_PI;
      s.flipped = flip == 1;
      Eigen::Matrix3d R = grasp.pose.linear() * Eigen::AngleAxisd(s.angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
      if (s.flipped) R = R * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      s.T_object_grasp = grasp.pose;
      s.T_object_grasp.linear() = R;
      s.deviation = 1.0 - std::abs(q0.dot(Eigen::Quaterniond(R)));
      if (s.deviation < 1e-15) s.deviation = 0.0;
      out.push_back(s);
    }
  }
  // Least deviation first; ties (+-theta, equal up to rounding) in sampling order.
  auto key = [](const OrientationSample& s) { return std::llround(s.deviation * 1e12); };
  std::stable_sort(out.begin(), out.end(),
                   [&](const OrientationSample& a, const OrientationSample& b) { return key(a) < key(b); });
  return out;
}

OrientationSearchResult search_orientations(const std::vector<Grasp>& candidates, const std::vector<double>& qualities,
                                            const Eigen::Isometry3d& T_base_object, const IkFunction& ik,
                                            const CollisionScene* scene, const OrientationSearchOptions& options,
                                            const ArmCheckFunction& arm) {
  return search(candidates, qualities, {}, T_base_object, ik, scene, options, arm);
}

OrientationSearchResult search_orientations(const std::vector<Grasp>& candidates,
                                            const std::vector<GraspQuality>& qualities,
                                            const Eigen::Isometry3d& T_base_object, const IkFunction& ik,
                                            const CollisionScene* scene, const OrientationSearchOptions& options,
                                            const ArmCheckFunction& arm) {
  std::vector<double> q;
  std::vector<std::string> why;
  for (const GraspQuality& g : qualities) {
    q.push_back(g.isotropy);
    why.push_back(g.ok() ? std::string() : std::string(to_string(g.status)) + ": " + g.reason);
  }
  return search(candidates, q, why, T_base_object, ik, scene, options, arm);
}

}  // namespace graspxfer
