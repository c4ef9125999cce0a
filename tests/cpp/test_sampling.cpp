#include <gtest/gtest.h>
#include <graspxfer/graspxfer.hpp>

#include <cmath>
#include <random>

using namespace graspxfer;

namespace {

// The top face of a box (size.x by size.y, height size.z) resting on the table z = 0, centred at
// `centre` (x, y), as a camera straight above sees it: points on the top face only, normals up.
void box_top(const Eigen::Vector3d& size, const Eigen::Vector2d& centre, int n, std::uint32_t seed, Cloud& p,
             Cloud& nrm) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  p.resize(n, 3);
  nrm.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    p.row(i) = Eigen::RowVector3d(centre.x() + u(rng) * size.x(), centre.y() + u(rng) * size.y(), size.z());
    nrm.row(i) = Eigen::RowVector3d(0, 0, 1);
  }
}

const Eigen::Vector4d kTable(0, 0, 1, 0);

// A ball of radius r resting on the table z = 0 at the origin, as a camera at `eye` sees it: the
// points of a Fibonacci lattice whose surface faces the camera by more than the sensor's grazing
// limit (|cos| 0.12), radial normals.
void ball_seen_from(double r, const Eigen::Vector3d& eye, Cloud& p, Cloud& nrm) {
  const Eigen::Vector3d c(0, 0, r);
  const int n = 6000;
  std::vector<Eigen::RowVector3d> pts, ns;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, a = i * M_PI * (3.0 - std::sqrt(5.0));
    const Eigen::Vector3d u(std::sqrt(1.0 - z * z) * std::cos(a), std::sqrt(1.0 - z * z) * std::sin(a), z);
    const Eigen::Vector3d x = c + r * u;
    if (x.z() < 0.002 || u.dot((eye - x).normalized()) < 0.12) continue;
    pts.push_back(x.transpose());
    ns.push_back(u.transpose());
  }
  p.resize(static_cast<Eigen::Index>(pts.size()), 3);
  nrm.resize(p.rows(), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    p.row(i) = pts[static_cast<std::size_t>(i)];
    nrm.row(i) = ns[static_cast<std::size_t>(i)];
  }
}

// The ball's chord through the grasp centre along its closing axis (0 when the axis misses it).
double chord(const Grasp& g, double r) {
  const Eigen::Vector3d c(0, 0, r), y = g.pose.linear().col(1), o = g.pose.translation();
  const double d2 = ((c - o) - (c - o).dot(y) * y).squaredNorm();
  return d2 < r * r ? 2.0 * std::sqrt(r * r - d2) : 0.0;
}

}  // namespace

TEST(SupportCompletion, SweepsTheFootprintOutlineDownToTheTable) {
  Cloud p, n;
  box_top(Eigen::Vector3d(0.06, 0.04, 0.05), Eigen::Vector2d(0.01, -0.02), 1500, 1, p, n);
  const SupportModel m = support_completion(p, n, kTable);
  EXPECT_EQ(m.observed_count, 1500);
  ASSERT_GT(m.completed_count, 200);
  EXPECT_EQ(m.points.rows(), m.observed_count + m.completed_count);
  EXPECT_TRUE(m.points.topRows(1500).isApprox(p));
  for (Eigen::Index i = m.observed_count; i < m.points.rows(); ++i) {
    const Eigen::Vector3d q = m.points.row(i).transpose();
    const Eigen::Vector3d nn = m.normals.row(i).transpose();
    ASSERT_GT(q.z(), 0.0);
    ASSERT_LT(q.z(), 0.05);
    EXPECT_NEAR(nn.norm(), 1.0, 1e-9);
    EXPECT_NEAR(nn.z(), 0.0, 1e-9);  // walls are upright
    // On the outline: within two grid cells of a side of the box, facing out of it.
    const Eigen::Vector2d d(q.x() - 0.01, q.y() + 0.02);
    EXPECT_GT(std::max(std::abs(d.x()) - 0.03, std::abs(d.y()) - 0.02), -0.009);
    EXPECT_GT(nn.head<2>().dot(d), 0.0);
  }
  // Without a plane (or switched off), the observation alone.
  EXPECT_EQ(support_completion(p, n, std::nullopt).completed_count, 0);
  SamplingOptions off;
  off.support_completion = false;
  EXPECT_EQ(support_completion(p, n, kTable, off).completed_count, 0);
  EXPECT_THROW(support_completion(p, n.topRows(10), kTable), std::invalid_argument);
  EXPECT_THROW(support_completion(p, n, Eigen::Vector4d(0, 0, 0, 1)), std::invalid_argument);
}

TEST(SampleGrasps, FindsAntipodalTopDownGraspsAcrossABoxSeenFromAbove) {
  Cloud p, n;
  box_top(Eigen::Vector3d(0.10, 0.04, 0.05), Eigen::Vector2d(0.0, 0.0), 2000, 2, p, n);
  const SupportModel m = support_completion(p, n, kTable);
  QualityOptions q;
  const GraspEvaluator ev(m.points, m.normals, q);
  SamplingOptions o;
  const SampledGrasps s = sample_grasps(m, ev, kTable, Eigen::Vector3d(0, 0, 0.6), o);
  ASSERT_FALSE(s.grasps.empty());
  EXPECT_LE(static_cast<int>(s.grasps.size()), o.max_grasps);
  ASSERT_EQ(s.grasps.size(), s.qualities.size());
  for (std::size_t i = 1; i < s.scores.size(); ++i) EXPECT_GE(s.scores[i - 1], s.scores[i]);
  const Grasp& best = s.grasps.front();
  const Eigen::Matrix3d R = best.pose.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  // Closing across the 4 cm side (the 10 cm side is wider than the 8.5 cm opening), approach
  // straight down, centred on the box, the fingertips clear of the table.
  EXPECT_GT(std::abs(R.col(1).y()), 0.99);
  EXPECT_LT(R.col(2).z(), -0.99);
  EXPECT_NEAR(best.width, 0.04, 0.006);
  EXPECT_LT(best.pose.translation().head<2>().norm(), 0.02);
  EXPECT_GE(best.pose.translation().z(), o.finger_tip + o.tip_clearance - 1e-9);
  EXPECT_GT(s.qualities.front().antipodal_score, 0.9);
  for (const Grasp& g : s.grasps) EXPECT_LE(g.width, q.max_opening + 1e-9);
  // The observed top face alone has no antipodal pair.
  const SupportModel top = support_completion(p, n, std::nullopt);
  const GraspEvaluator ev_top(top.points, top.normals, q);
  EXPECT_TRUE(sample_grasps(top, ev_top, std::nullopt, Eigen::Vector3d(0, 0, 0.6), o).grasps.empty());
  // Deterministic.
  const SampledGrasps again = sample_grasps(m, ev, kTable, Eigen::Vector3d(0, 0, 0.6), o);
  ASSERT_EQ(again.grasps.size(), s.grasps.size());
  EXPECT_TRUE(again.grasps.front().pose.isApprox(best.pose, 0.0));
}

TEST(SupportCompletion, SweepsALimbsWallDownWhereARoundPartsFarSideIs) {
  // A 37 mm ball seen at 45 degrees: the footprint of what the camera sees ends at the ball's far
  // limb, well inside its true outline. A wall swept down from there lies inside the ball, and
  // grasps closing onto it are narrower than the ball (the gripper pushes it on the approach).
  // With the camera's position the limb's wall goes where the far side of a ball of the limb's
  // height is: every wall point then lies on the ball's outline, and every sampled grasp closes on
  // the ball's own surface.
  const double r = 0.037;
  const Eigen::Vector3d eye = Eigen::Vector3d(0, 0, r) + 0.6 * Eigen::Vector3d(-std::sqrt(0.5), 0, std::sqrt(0.5));
  Cloud p, n;
  ball_seen_from(r, eye, p, n);
  SamplingOptions o;
  QualityOptions q;
  const SupportModel walls = support_completion(p, n, kTable, o);
  const SupportModel limbs = support_completion(p, n, kTable, o, eye);
  ASSERT_EQ(limbs.completed_count, walls.completed_count);
  int inside = 0, moved = 0;
  for (Eigen::Index i = walls.observed_count; i < walls.points.rows(); ++i) {
    inside += walls.points.row(i).head<2>().norm() < r - 0.008;
    moved += (limbs.points.row(i) - walls.points.row(i)).norm() > 1e-9;
    EXPECT_GT(limbs.points.row(i).head<2>().norm(), r - 0.006) << limbs.points.row(i);
    EXPECT_LT(limbs.points.row(i).head<2>().norm(), r + 0.006) << limbs.points.row(i);
  }
  EXPECT_GT(inside, 20);  // the walls swept down from the limb
  EXPECT_GE(moved, inside);
  auto narrowest = [&](const SupportModel& m) {  // the least width - chord over the sampled grasps
    const GraspEvaluator ev(m.points, m.normals, q);
    const SampledGrasps s = sample_grasps(m, ev, kTable, eye, o);
    EXPECT_FALSE(s.grasps.empty());
    double worst = std::numeric_limits<double>::infinity();
    for (const Grasp& g : s.grasps) worst = std::min(worst, g.width - chord(g, r));
    return worst;
  };
  EXPECT_LT(narrowest(walls), -0.01);   // a far contact on the wall inside the ball
  EXPECT_GT(narrowest(limbs), -0.006);  // within a cell and a half of the ball
  // The top face of a box seen at 45 degrees faces the camera at its far edge: an edge, its walls
  // stay where they were.
  Cloud bp, bn;
  box_top(Eigen::Vector3d(0.06, 0.04, 0.05), Eigen::Vector2d(0.0, 0.0), 1500, 3, bp, bn);
  const Eigen::Vector3d box_eye(-0.42, 0.0, 0.47);
  EXPECT_TRUE(support_completion(bp, bn, kTable, o, box_eye)
                  .points.isApprox(support_completion(bp, bn, kTable, o).points, 0.0));
  EXPECT_THROW(support_completion(p, n, kTable, o, Eigen::Vector3d(std::nan(""), 0, 0)), std::invalid_argument);
}

TEST(SampleGrasps, TheJawsPassThePartWhereItIsWidest) {
  // A bar 40 mm wide and 8 mm tall with a 20 mm rib along its top, as a model with outward
  // normals (its walls and the bar's top beside the rib): the rib's sides are antipodal 20 mm apart, but jaws closing
  // on them less than a finger's reach (10 mm) above the bar meet the bar. Those grasps are opened over the bar (40 mm)
  // and centred on it; grasps higher up on the rib keep the rib's width.
  std::vector<Eigen::RowVector3d> pts, ns;
  for (double x = -0.05; x <= 0.05 + 1e-9; x += 0.002)
    for (int side = -1; side <= 1; side += 2) {
      for (double z = 0.0085; z < 0.0215 + 1e-9; z += 0.001) {
        pts.emplace_back(x, side * 0.010, z);
        ns.emplace_back(0, side, 0);
      }
      for (double z = 0.001; z < 0.0075 + 1e-9; z += 0.001) {
        pts.emplace_back(x, side * 0.020, z);
        ns.emplace_back(0, side, 0);
      }
      for (double y = 0.011; y < 0.0195 + 1e-9; y += 0.001) {  // the bar's top beside the rib
        pts.emplace_back(x, side * y, 0.008);
        ns.emplace_back(0, 0, 1);
      }
    }
  SupportModel m;
  m.points.resize(static_cast<Eigen::Index>(pts.size()), 3);
  m.normals.resize(m.points.rows(), 3);
  for (Eigen::Index i = 0; i < m.points.rows(); ++i) {
    m.points.row(i) = pts[static_cast<std::size_t>(i)];
    m.normals.row(i) = ns[static_cast<std::size_t>(i)];
  }
  m.completed_count = m.points.rows();  // outward normals as given
  SamplingOptions o;
  o.num_seeds = 600;
  o.max_grasps = 200;
  o.min_separation = 0.0;
  const GraspEvaluator ev(m.points, m.normals, QualityOptions{});
  const SampledGrasps s = sample_grasps(m, ev, kTable, Eigen::Vector3d(0, 0, 0.6), o);
  int low = 0, high = 0;
  for (const Grasp& g : s.grasps) {
    if (std::abs(g.pose.linear().col(1).y()) < 0.99) continue;  // along the bar: wider than the opening
    EXPECT_LT(std::abs(g.pose.translation().y()), 0.001) << g.name;
    const double z = g.pose.translation().z();
    if (z - o.finger_tip <= 0.008 + 1e-9) {  // the fingertips reach down to the bar's top
      ++low;
      EXPECT_GT(g.width, 0.0375) << g.name << " at " << z;  // over the bar (its top reaches 19 mm out)
    } else {
      ++high;
      EXPECT_NEAR(g.width, 0.020, 1e-3) << g.name << " at " << z;
    }
  }
  EXPECT_GT(low, 0);
  EXPECT_GT(high, 0);
}

TEST(SampleGrasps, RejectsBadOptionsNamingTheField) {
  SamplingOptions o;
  o.num_seeds = 0;
  try {
    check_sampling_options(o, "sampling");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sampling.num_seeds"), std::string::npos);
  }
  o = SamplingOptions{};
  o.completion_step = std::nan("");
  EXPECT_THROW(check_sampling_options(o), std::invalid_argument);
  o = SamplingOptions{};
  o.max_axis_tilt = 2.0;
  EXPECT_THROW(check_sampling_options(o), std::invalid_argument);
}

TEST(Planner, GraspsAnUnknownObjectBySamplingAndSaysSo) {
  // A bar template; the object is a 5 x 5 x 7 cm box seen from above, which no bar explains.
  TemplateDatabase db;
  Template t;
  t.category = "bar";
  t.name = "bar_a";
  {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    t.cloud.resize(1200, 3);
    t.normals.resize(1200, 3);
    for (int i = 0; i < 1200; ++i) {
      const double x = u(rng) * 0.20, a = (u(rng) + 0.5) * 2 * M_PI;
      t.cloud.row(i) = Eigen::RowVector3d(x, 0.004 * std::cos(a), 0.004 * std::sin(a) + 0.004);
      t.normals.row(i) = Eigen::RowVector3d(0, std::cos(a), std::sin(a));
    }
    Grasp g;
    g.name = "middle";
    g.width = 0.02;
    g.pose.linear() << 0, 0, 1, 0, 1, 0, -1, 0, 0;  // x = y cross z
    g.pose.linear().col(0) = g.pose.linear().col(1).cross(g.pose.linear().col(2));
    g.pose.translation() = Eigen::Vector3d(0, 0, 0.004);
    t.grasps = {g};
  }
  db.add(t);
  PlannerConfig c;
  c.T_base_camera = Eigen::Translation3d(0.5, 0.0, 0.0) * Eigen::Isometry3d::Identity();
  c.table_plane = kTable;
  c.completion.viewpoint = Eigen::Vector3d(0, 0, 0.6);
  c.recognition.viewpoint = Eigen::Vector3d(0, 0, 0.6);
  Cloud p, n;
  box_top(Eigen::Vector3d(0.05, 0.05, 0.07), Eigen::Vector2d(0.0, 0.0), 1500, 4, p, n);
  const Planner planner(db, Robot::fanuc_lr_mate_200id_7l(), c);
  const GraspPlan plan = planner.plan(p, &n);
  EXPECT_FALSE(plan.recognition.known);
  ASSERT_TRUE(plan.ok()) << plan.message;
  EXPECT_EQ(plan.category, "unknown");
  EXPECT_EQ(plan.source, GraspSource::Sampled);
  EXPECT_EQ(plan.template_index, -1);
  EXPECT_GT(plan.sampled_model.completed_count, 0);
  EXPECT_NEAR(plan.grasp.width, 0.05, 0.006);
  EXPECT_LT(plan.T_camera_grasp.translation().head<2>().norm(), 0.02);
  EXPECT_EQ(plan.joints.size(), 6);
  EXPECT_GT(plan.seconds("sampling"), 0.0);
  const std::string json = to_json(plan);
  EXPECT_NE(json.find("\"source\": \"sampled\""), std::string::npos);
  // skip: the paper's behaviour.
  c.unknown_objects = UnknownObjects::Skip;
  const GraspPlan skipped = Planner(db, Robot::fanuc_lr_mate_200id_7l(), c).plan(p, &n);
  EXPECT_EQ(skipped.status, PlanStatus::UnknownCategory);
  EXPECT_EQ(skipped.source, GraspSource::None);
  // The config round-trips the new fields.
  const PlannerConfig back = PlannerConfig::from_json(c.to_json());
  EXPECT_EQ(back.unknown_objects, UnknownObjects::Skip);
  EXPECT_EQ(back.sampling.num_seeds, c.sampling.num_seeds);
}

TEST(SupportCompletion, RefusesACloudFarAboveItsPlaneInsteadOfSweepingForever) {
  Cloud p, n;
  box_top(Eigen::Vector3d(0.2, 0.2, 0.05), Eigen::Vector2d(0.0, 0.0), 2000, 5, p, n);
  // The same points read as millimetres would stand 50 m above the table.
  const Eigen::Vector4d far_plane(0, 0, 1, 1e4);
  try {
    support_completion(p, n, far_plane);
    FAIL() << "swept a column 10 km high";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("metres"), std::string::npos) << e.what();
  }
  // A tiny search radius does not turn the axis search into millions of steps.
  const SupportModel m = support_completion(p, n, kTable);
  QualityOptions q;
  q.search_radius = 1e-7;
  q.axis_tolerance = 1e-7;
  const GraspEvaluator ev(m.points, m.normals, q);
  const SampledGrasps s = sample_grasps(m, ev, kTable, Eigen::Vector3d(0, 0, 0.6));
  EXPECT_LT(s.seconds, 5.0);
}
