#include "graspxfer/grasping/pose_refinement.hpp"

#include "grasping/fields.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace graspxfer {

void check_pose_refinement_options(const PoseRefinementOptions& o, const char* name) {
  fields::check_fields(o, std::string(name) + ".");
  const double poses = static_cast<double>(o.closing_steps) * o.approach_steps * o.rotation_steps * o.tilt_steps;
  if (poses > 20000) {
    std::ostringstream m;
    m << name << ".closing_steps * approach_steps * rotation_steps * tilt_steps: must be at most 20000 (got " << poses
      << ")";
    throw std::invalid_argument(m.str());
  }
}

namespace {

// Scans from the chosen pose along the approach in half grid steps each way to the first invalid
// pose (at most four times the bound) and moves `out` to the middle of the valid run, within bounds.
void centre_along_approach(const GraspEvaluator& evaluator, const PoseRefinementOptions& o, const ContactCheck& accept,
                           PoseRefinement& out) {
  const double h = o.max_approach_shift / (o.approach_steps - 1);
  const double reach = 4.0 * o.max_approach_shift;
  const Grasp base = out.grasp;
  auto valid_at = [&](double dz) {
    Grasp g = base;
    g.pose = base.pose * Eigen::Translation3d(0.0, 0.0, dz);
    const GraspQuality qz = evaluator.evaluate(g);
    ++out.evaluations;
    return qz.ok() && (!accept || accept(qz));
  };
  double extent[2] = {0.0, 0.0};
  for (int dir = 0; dir < 2; ++dir) {
    const double sign = dir == 0 ? 1.0 : -1.0;
    for (double d = h; d <= reach + 1e-12; d += h) {
      if (!valid_at(sign * d)) break;
      extent[dir] = d;
    }
  }
  const double shift =
      std::clamp(out.approach_shift + 0.5 * (extent[0] - extent[1]), -o.max_approach_shift, o.max_approach_shift) -
      out.approach_shift;
  if (std::abs(shift) > 1e-12) {
    Grasp g = base;
    g.pose = base.pose * Eigen::Translation3d(0.0, 0.0, shift);
    const GraspQuality qz = evaluator.evaluate(g);
    ++out.evaluations;
    if (qz.ok() && (!accept || accept(qz))) {
      out.grasp = g;
      out.quality = qz;
      out.approach_shift += shift;
    }
  }
}

}  // namespace

PoseRefinement refine_grasp_pose(const GraspEvaluator& evaluator, const Grasp& grasp, const PoseRefinementOptions& o,
                                 const ContactCheck& accept) {
  check_pose_refinement_options(o, "options");
  check_grasp(grasp, "grasp");
  const std::array<int, 4> n{o.closing_steps, o.approach_steps, o.rotation_steps, o.tilt_steps};
  const std::array<double, 4> bound{o.max_closing_shift, o.max_approach_shift, o.max_rotation, o.max_tilt};
  auto value = [&](int d, int i) { return n[d] > 1 ? bound[d] * (2.0 * i / (n[d] - 1) - 1.0) : 0.0; };
  const int total = n[0] * n[1] * n[2] * n[3];
  auto flat = [&](const std::array<int, 4>& i) { return ((i[0] * n[1] + i[1]) * n[2] + i[2]) * n[3] + i[3]; };
  auto unflat = [&](int f) {
    std::array<int, 4> i{};
    for (int d = 3; d >= 0; --d) {
      i[d] = f % n[d];
      f /= n[d];
    }
    return i;
  };
  auto pose_at = [&](const std::array<int, 4>& i) {
    Grasp g = grasp;
    g.pose = grasp.pose * Eigen::Translation3d(0.0, value(0, i[0]), value(1, i[1])) *
             Eigen::AngleAxisd(value(2, i[2]), Eigen::Vector3d::UnitZ()) *
             Eigen::AngleAxisd(value(3, i[3]), Eigen::Vector3d::UnitX());
    return g;
  };

  // Grid poses are evaluated on first use: a transferred pose that is already robust needs only
  // its axis neighbours.
  std::vector<GraspQuality> q(static_cast<std::size_t>(total));
  std::vector<signed char> state(static_cast<std::size_t>(total), -1);  // -1 not evaluated, 0 invalid, 1 valid
  int evaluations = 0;
  auto is_valid = [&](int f) {
    signed char& st = state[static_cast<std::size_t>(f)];
    if (st < 0) {
      GraspQuality& qf = q[static_cast<std::size_t>(f)];
      qf = evaluator.evaluate(pose_at(unflat(f)));
      ++evaluations;
      st = (qf.ok() && (!accept || accept(qf))) ? 1 : 0;
    }
    return st == 1;
  };
  auto robustness = [&](int f) {
    const std::array<int, 4> i = unflat(f);
    double sum = 0.0;
    for (int d = 0; d < 4; ++d) {
      int margin = o.robust_steps;
      for (int dir = -1; dir <= 1; dir += 2) {
        std::array<int, 4> j = i;
        for (int k = 1; k <= o.robust_steps; ++k) {
          j[d] = i[d] + dir * k;
          if (j[d] < 0 || j[d] >= n[d]) break;  // valid beyond the grid
          if (!is_valid(flat(j))) {
            margin = std::min(margin, k - 1);
            break;
          }
        }
      }
      sum += static_cast<double>(margin) / o.robust_steps;
    }
    return sum / 4.0;
  };
  auto displacement = [&](const std::array<int, 4>& i) {
    double s = 0.0;
    for (int d = 0; d < 4; ++d)
      if (n[d] > 1) s += std::pow(2.0 * i[d] / (n[d] - 1) - 1.0, 2);
    return std::sqrt(s / 4.0);
  };

  const int centre = flat({n[0] / 2, n[1] / 2, n[2] / 2, n[3] / 2});
  PoseRefinement out;
  out.grasp = grasp;
  const bool centre_valid = is_valid(centre);
  out.transferred_quality = q[static_cast<std::size_t>(centre)];
  out.quality = out.transferred_quality;
  if (centre_valid) out.transferred_robustness = robustness(centre);
  // Fully robust already: keep it (only the centring below may move it along the approach).
  const bool search = !(centre_valid && out.transferred_robustness >= 1.0);
  int best = -1;
  double best_score = -1.0, best_robust = 0.0;
  for (int f = 0; f < total; ++f) {
    if (!search && f != centre) continue;
    if (!is_valid(f)) continue;
    const double r = robustness(f);
    const double s = r + o.antipodal_weight * q[static_cast<std::size_t>(f)].antipodal_score -
                     o.displacement_weight * displacement(unflat(f));
    if (best < 0 || s > best_score) {
      best = f;
      best_score = s;
      best_robust = r;
    }
  }
  out.evaluations = evaluations;
  if (best < 0) return out;
  const std::array<int, 4> i = unflat(best);
  out.valid = true;
  out.grasp = pose_at(i);
  out.quality = q[static_cast<std::size_t>(best)];
  out.score = best_score;
  out.robustness = best_robust;
  out.closing_shift = value(0, i[0]);
  out.approach_shift = value(1, i[1]);
  out.rotation = value(2, i[2]);
  out.tilt = value(3, i[3]);

  // Centre along the approach: the pads should sit in the middle of the band of the faces they
  // press on, not at its edge.
  if (n[1] > 1 && o.max_approach_shift > 0.0) centre_along_approach(evaluator, o, accept, out);
  out.moved = !out.grasp.pose.isApprox(grasp.pose, 0.0);
  return out;
}

std::optional<LevelledGrasp> level_near_table(const GraspEvaluator& evaluator, const Grasp& g,
                                              const Eigen::Vector4d& plane, double max_height, double max_tilt) {
  const double len = plane.head<3>().norm();
  if (!(len > 0.0) || !plane.allFinite()) throw std::invalid_argument("plane: must be finite with a non-zero normal");
  const Eigen::Vector3d n = plane.head<3>() / len;
  const double offset = plane(3) / len;
  const double height = n.dot(g.pose.translation()) + offset;
  if (!(height > 0.0 && height < max_height)) return std::nullopt;
  const Eigen::Vector3d y = g.pose.linear().col(1);
  const double s = y.dot(n);
  const double tilt = std::asin(std::min(1.0, std::abs(s)));
  if (!(tilt > 1e-4 && tilt <= max_tilt)) return std::nullopt;
  LevelledGrasp level{g, GraspQuality{}, tilt};
  level.grasp.pose.linear() =
      Eigen::Quaterniond::FromTwoVectors(y, (y - s * n).normalized()).toRotationMatrix() * g.pose.linear();
  level.quality = evaluator.evaluate(level.grasp);
  if (!level.quality.ok()) return std::nullopt;
  return level;
}

}  // namespace graspxfer
