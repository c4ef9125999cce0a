// The scene stages of Planner::plan_scene (stages.hpp): the order in which a scene's objects are
// planned (accessibility from above the support), the rest of the scene as obstacles, the choice
// among the plans, and why each plan that was not chosen was not.
#include "planner/stages.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

namespace graspxfer {
namespace detail {

Accessibility accessibility(const std::vector<const Cloud*>& objects, const Eigen::Vector4d& plane, double radius,
                            double clearance) {
  Accessibility out;
  out.covered.assign(objects.size(), 0.0);
  out.top.assign(objects.size(), 0.0);
  const Eigen::Vector3d n = plane.head<3>().normalized();
  // Two axes across the plane; points binned into square cells of `radius` over them.
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  using Cell = std::pair<std::int64_t, std::int64_t>;
  struct Top {
    double h[2] = {-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    int obj[2] = {-1, -1};
    void add(double height, int k) {  // the highest point and the highest of another object
      if (k == obj[0]) {
        h[0] = std::max(h[0], height);
      } else if (height > h[0]) {
        if (obj[0] >= 0) h[1] = h[0], obj[1] = obj[0];
        h[0] = height, obj[0] = k;
      } else if (k == obj[1]) {
        h[1] = std::max(h[1], height);
      } else if (height > h[1]) {
        h[1] = height, obj[1] = k;
      }
    }
    double other_than(int k) const { return obj[0] != k ? h[0] : h[1]; }
  };
  std::map<Cell, Top> cells;
  const auto cell_of = [&](const Eigen::Vector3d& p) {
    return Cell{static_cast<std::int64_t>(std::floor(u.dot(p) / radius)),
                static_cast<std::int64_t>(std::floor(v.dot(p) / radius))};
  };
  const auto height = [&](const Eigen::Vector3d& p) { return n.dot(p) + plane[3] / plane.head<3>().norm(); };
  for (std::size_t k = 0; k < objects.size(); ++k)
    for (Eigen::Index i = 0; i < objects[k]->rows(); ++i) {
      const Eigen::Vector3d p = objects[k]->row(i).transpose();
      if (!p.allFinite()) continue;
      cells[cell_of(p)].add(height(p), static_cast<int>(k));
    }
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const Cloud& P = *objects[k];
    std::size_t covered = 0, counted = 0;
    double top = -std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      const Eigen::Vector3d p = P.row(i).transpose();
      if (!p.allFinite()) continue;
      ++counted;
      const double h = height(p);
      top = std::max(top, h);
      const Cell c = cell_of(p);
      double above = -std::numeric_limits<double>::infinity();
      for (std::int64_t a = -1; a <= 1; ++a)
        for (std::int64_t b = -1; b <= 1; ++b) {
          const auto it = cells.find(Cell{c.first + a, c.second + b});
          if (it != cells.end()) above = std::max(above, it->second.other_than(static_cast<int>(k)));
        }
      covered += above > h + clearance;
    }
    out.covered[k] = counted ? static_cast<double>(covered) / static_cast<double>(counted) : 0.0;
    out.top[k] = counted ? top : 0.0;
  }
  return out;
}

SceneOrder scene_order(const std::vector<perception::SegmentedObject>& objects,
                       const std::optional<Eigen::Vector4d>& plane, const PlannerConfig& config) {
  SceneOrder out;
  out.order.resize(objects.size());
  std::iota(out.order.begin(), out.order.end(), 0);
  out.under.assign(objects.size(), false);
  if (!plane) return out;
  std::vector<const Cloud*> clouds;
  for (const auto& o : objects) clouds.push_back(&o.cloud);
  Accessibility a = accessibility(clouds, *plane, 0.01, 0.01);
  out.covered = std::move(a.covered);
  out.top = std::move(a.top);
  if (!config.prefer_accessible) return out;
  for (std::size_t k = 0; k < objects.size(); ++k) out.under[k] = out.covered[k] > config.max_covered;
  std::stable_sort(out.order.begin(), out.order.end(), [&](int a, int b) {
    if (out.is_covered(a) != out.is_covered(b)) return !out.is_covered(a);
    return out.top[static_cast<std::size_t>(a)] > out.top[static_cast<std::size_t>(b)];
  });
  return out;
}

Cloud other_objects(const std::vector<perception::SegmentedObject>& objects, int k) {
  Eigen::Index rows = 0;
  for (std::size_t j = 0; j < objects.size(); ++j) rows += static_cast<int>(j) == k ? 0 : objects[j].cloud.rows();
  Cloud others(rows, 3);
  rows = 0;
  for (std::size_t j = 0; j < objects.size(); ++j)
    if (static_cast<int>(j) != k) {
      others.middleRows(rows, objects[j].cloud.rows()) = objects[j].cloud;
      rows += objects[j].cloud.rows();
    }
  return others;
}

double choice_score(const PlannerConfig& config, const GraspPlan& plan, bool covered) {
  return plan.candidates[static_cast<std::size_t>(plan.chosen)].rank_score +
         (config.prefer_known && plan.source == GraspSource::Transferred ? 10.0 : 0.0) + (covered ? 0.0 : 100.0);
}

bool choice_is_final(const PlannerConfig& config, const ScenePlan& scene, const SceneOrder& order) {
  if (scene.chosen_object < 0 || config.plan_all_objects) return false;
  const GraspPlan& c = scene.objects[static_cast<std::size_t>(scene.chosen_object)];
  const int ck = scene.object_indices[static_cast<std::size_t>(scene.chosen_object)];
  return (!config.prefer_known || c.source == GraspSource::Transferred) && !order.is_covered(ck);
}

std::vector<std::string> skip_reasons(const PlannerConfig& config, const ScenePlan& scene, const SceneOrder& order) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const GraspPlan& p = scene.objects[i];
    const int k = scene.object_indices[i];
    std::ostringstream why;
    if (static_cast<int>(i) == scene.chosen_object) {
    } else if (!p.ok()) {
      why << "no executable grasp (" << to_string(p.status) << ")";
    } else {
      const GraspPlan& c = scene.objects[static_cast<std::size_t>(scene.chosen_object)];
      const int ck = scene.object_indices[static_cast<std::size_t>(scene.chosen_object)];
      if (order.is_covered(k) && !order.is_covered(ck))
        why << "lies under another object (" << 100.0 * scene.covered[static_cast<std::size_t>(k)]
            << " % of its points covered > max_covered " << 100.0 * config.max_covered << " %)";
      else if (config.prefer_known && p.source != GraspSource::Transferred && c.source == GraspSource::Transferred)
        why << "its grasp is sampled; object " << ck << " has a transferred one (prefer_known)";
      else
        why << "its grasp ranks below object " << ck << "'s (rank score "
            << p.candidates[static_cast<std::size_t>(p.chosen)].rank_score << " < "
            << c.candidates[static_cast<std::size_t>(c.chosen)].rank_score << ")";
    }
    out.push_back(why.str());
  }
  return out;
}

void set_scene_status(ScenePlan& scene) {
  const std::size_t n = scene.segmentation.objects.size();
  if (n == 0) {
    scene.status = PlanStatus::NoObject;
    scene.message = "segmentation found no object: " + scene.segmentation.message;
  } else if (scene.chosen_object >= 0) {
    scene.status = PlanStatus::Ok;
    scene.message = "object " + std::to_string(scene.object_indices[static_cast<std::size_t>(scene.chosen_object)]) +
                    " of " + std::to_string(n) + ": " + scene.chosen().message;
  } else {
    // Report the most advanced failure: the furthest stage any object reached.
    scene.status = scene.objects.front().status;
    for (const auto& p : scene.objects)
      if (static_cast<int>(p.status) > static_cast<int>(scene.status)) scene.status = p.status;
    scene.message = "no executable grasp on any of the " + std::to_string(scene.objects.size()) + " objects";
  }
}

}  // namespace detail
}  // namespace graspxfer
