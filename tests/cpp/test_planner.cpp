#include <gtest/gtest.h>
#include <graspxfer/graspxfer.hpp>
#include <graspxfer/planner/planner.hpp>

#include "../../cpp/src/planner/stages.hpp"
#include "perception_scenes.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

using namespace graspxfer;

namespace {

// A box-shaped bar 12 x 4 x 2 cm lying on a table at z = 0 (table frame = camera frame here); no
// cross-section symmetry beyond 180 degrees, so the grasp axis is well defined.
Cloud bar(int n, std::uint32_t seed, double length = 0.12) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d size(length, 0.04, 0.02);
  Cloud p(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d q(u(rng) * size.x(), u(rng) * size.y(), u(rng) * size.z());
    const int face = i % 6, axis = face / 2;
    q[axis] = (face % 2 ? 0.5 : -0.5) * size[axis];
    p.row(i) = (q + Eigen::Vector3d(0, 0, 0.01)).transpose();
  }
  return p;
}

Cloud bar_normals(const Cloud& p, double length = 0.12) {
  Cloud n(p.rows(), 3);
  const Eigen::Vector3d half(length / 2, 0.02, 0.01);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Eigen::Vector3d q = p.row(i).transpose() - Eigen::Vector3d(0, 0, 0.01);
    Eigen::Index axis;
    (q.cwiseAbs() - half).maxCoeff(&axis);
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    v[axis] = q[axis] > 0 ? 1.0 : -1.0;
    n.row(i) = v.transpose();
  }
  return n;
}

// A top-down grasp across the bar's width at its middle: approach -z, closing along y.
Grasp top_grasp() {
  Grasp g;
  g.name = "middle";
  g.width = 0.06;
  Eigen::Matrix3d R;
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(2) = -Eigen::Vector3d::UnitZ();
  R.col(0) = R.col(1).cross(R.col(2));
  g.pose.linear() = R;
  g.pose.translation() = Eigen::Vector3d(0, 0, 0.01);
  return g;
}

Template bar_template(const std::string& category, const std::string& name, int n, std::uint32_t seed,
                      std::vector<Grasp> grasps, double length = 0.12) {
  Template t;
  t.category = category;
  t.name = name;
  t.cloud = bar(n, seed, length);
  t.normals = bar_normals(t.cloud, length);
  t.grasps = std::move(grasps);
  return t;
}

PlannerConfig cell_config() {
  PlannerConfig c;
  // The robot base 0.5 m behind the table origin, camera frame = table frame (z up).
  c.T_base_camera = Eigen::Translation3d(0.5, 0.0, 0.0) * Eigen::Isometry3d::Identity();
  c.table_plane = Eigen::Vector4d(0, 0, 1, 0);
  c.gripper.finger_tip = 0.002;
  return c;
}

}  // namespace

TEST(PlannerConfig, JsonAndYamlRoundTrip) {
  PlannerConfig c = cell_config();
  c.quality.friction = 0.37;
  c.recognition.align.yaw_steps = 6;
  c.rank_by = RankBy::Epsilon;
  c.ik_seed = Eigen::VectorXd::Constant(6, 0.1);
  c.quality.ignore_approach_tilt = false;
  c.orientation_search.backoff_step = 0.0025;
  c.orientation_search.min_tip_reach = 0.003;
  const std::string dir = ::testing::TempDir();
  for (const char* ext : {".json", ".yaml"}) {
    const std::string path = dir + "/planner_config" + ext;
    c.save(path);
    const PlannerConfig d = PlannerConfig::load(path);
    EXPECT_EQ(d.to_json(), c.to_json()) << ext;
    EXPECT_DOUBLE_EQ(d.quality.friction, 0.37);
    EXPECT_EQ(d.recognition.align.yaw_steps, 6);
    EXPECT_EQ(d.rank_by, RankBy::Epsilon);
    EXPECT_FALSE(d.quality.ignore_approach_tilt);
    EXPECT_DOUBLE_EQ(d.orientation_search.backoff_step, 0.0025);
    EXPECT_DOUBLE_EQ(d.orientation_search.min_tip_reach, 0.003);
    ASSERT_TRUE(d.table_plane.has_value());
    EXPECT_DOUBLE_EQ((*d.table_plane)[2], 1.0);
    EXPECT_LT((d.T_base_camera.matrix() - c.T_base_camera.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(PlannerConfig, TheOrientationSearchsOldSectionNameStillReads) {
  // "refinement" was the section's name up to 0.2: it still reads; files are written with the new one.
  const PlannerConfig c = PlannerConfig::from_json(R"({"refinement": {"num_rotations": 7, "backoff_step": 0.002}})");
  EXPECT_EQ(c.orientation_search.num_rotations, 7);
  EXPECT_DOUBLE_EQ(c.orientation_search.backoff_step, 0.002);
  const std::string text = c.to_json();
  EXPECT_NE(text.find("\"orientation_search\""), std::string::npos);
  EXPECT_EQ(text.find("\"refinement\""), std::string::npos);
  EXPECT_EQ(PlannerConfig::from_json(text).orientation_search.num_rotations, 7);
}

TEST(PlannerConfig, RejectsBadFilesNamingTheField) {
  auto expect_error = [](const std::string& text, const std::string& needle) {
    try {
      PlannerConfig::from_json(text, "cfg.json");
      FAIL() << "accepted " << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"quality": {"frictoin": 0.3}})", "cfg.json: quality: unknown field 'frictoin'");
  expect_error(R"({"quality": {"friction": "high"}})", "cfg.json: quality.friction: expected a number");
  expect_error(R"({"rank_by": "best"})", "cfg.json: rank_by: expected one of isotropy, epsilon, antipodal");
  expect_error(R"({"T_base_camera": [[1,0,0,0],[0,1,0,0],[0,0,2,0],[0,0,0,1]]})", "T_base_camera");
  expect_error(R"({"max_distortion": 0.5})", "max_distortion");
  expect_error(R"({"refinement": {"backoff_step": -0.001}})", "orientation_search.backoff_step");
  expect_error(R"({"refinement": {}, "orientation_search": {}})",
               "orientation_search: given twice, also as 'refinement'");
  expect_error("{not json", "not valid JSON");
  EXPECT_THROW(PlannerConfig::load("/nonexistent/config.yaml"), ConfigError);
  EXPECT_THROW(PlannerConfig::load("config.toml"), ConfigError);
  // Every field is optional.
  EXPECT_EQ(PlannerConfig::from_json("{}").to_json(), PlannerConfig().to_json());
}

TEST(Planner, PlansAReachableCollisionFreeGraspOnAKnownObject) {
  TemplateDatabase db;
  db.add(bar_template("bar", "bar_a", 1500, 1, {top_grasp()}));
  const Planner planner(db, Robot::fanuc_lr_mate_200id_7l(), cell_config());
  // The object: another scan of the bar, turned by 40 degrees and moved on the table.
  const Eigen::Isometry3d T_move =
      Eigen::Translation3d(0.03, -0.05, 0.0) * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ());
  const Cloud raw = bar(2000, 2);
  const Cloud obj = (raw * T_move.linear().transpose()).rowwise() + T_move.translation().transpose();
  const Cloud nrm = bar_normals(raw) * T_move.linear().transpose();
  const GraspPlan plan = planner.plan(obj, &nrm);
  ASSERT_TRUE(plan.ok()) << plan.message << " / "
                         << (plan.orientation_search.candidates.empty() ? ""
                                                                        : plan.orientation_search.candidates[0].reason);
  EXPECT_EQ(plan.category, "bar");
  ASSERT_EQ(plan.candidates.size(), 1u);
  EXPECT_GT(plan.candidates[0].quality.isotropy, 0.0);
  // The chosen grasp centre is where the moved taught grasp is (the bar's centre line, up to
  // the bar's symmetric slide along its length).
  const Eigen::Vector3d c = T_move.inverse() * plan.T_camera_grasp.translation();
  EXPECT_LT(std::abs(c.y()), 0.005);
  EXPECT_LT(std::abs(c.z() - 0.01), 0.005);
  EXPECT_LT(std::abs(c.x()), 0.02);
  // The closing axis stays across the bar (the rigid truth up to the bar's 180-degree symmetry).
  EXPECT_GT(std::abs((T_move.linear() * Eigen::Vector3d::UnitY()).dot(plan.T_camera_grasp.linear().col(1))), 0.95);
  // The joint solution reaches the flange pose the plan states, within limits.
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  ASSERT_EQ(plan.joints.size(), 6);
  EXPECT_TRUE(robot.within_limits(plan.joints, 1e-9));
  EXPECT_LT((robot.fk(plan.joints).matrix() - plan.T_base_flange.matrix()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_TRUE(
      (plan.T_base_flange * planner.config().T_flange_grasp).matrix().isApprox(plan.T_base_grasp.matrix(), 1e-9));
  EXPECT_GT(plan.seconds("total"), 0.0);
  EXPECT_GE(plan.seconds("total"), plan.seconds("recognition"));
  // JSON report names the status and the chosen grasp.
  const std::string json = to_json(plan);
  EXPECT_NE(json.find("\"status\": \"ok\""), std::string::npos);
  EXPECT_NE(json.find("\"T_base_flange\""), std::string::npos);
}

TEST(Planner, ReportsWhyNothingIsExecutable) {
  TemplateDatabase db;
  db.add(bar_template("bar", "bar_a", 600, 3, {top_grasp()}));
  PlannerConfig far = cell_config();
  far.T_base_camera = Eigen::Translation3d(3.0, 0.0, 0.0) * Eigen::Isometry3d::Identity();  // out of reach
  const Planner planner(db, Robot::fanuc_lr_mate_200id_7l(), far);
  const Cloud obj = bar(500, 4);
  const GraspPlan plan = planner.plan(obj);
  EXPECT_EQ(plan.status, PlanStatus::NoFeasibleGrasp) << plan.message;
  ASSERT_FALSE(plan.orientation_search.candidates.empty());
  EXPECT_GT(plan.orientation_search.candidates[0].ik_failures, 0);
  EXPECT_EQ(plan.joints.size(), 0);
  // Too few points is a status, not an exception.
  EXPECT_EQ(planner.plan(obj.topRows(5)).status, PlanStatus::TooFewPoints);
  // A sphere is not a bar: unknown category.
  Cloud ball(400, 3);
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  for (int i = 0; i < 400; ++i) {
    Eigen::Vector3d v(g(rng), g(rng), g(rng));
    ball.row(i) = (0.05 * v.normalized()).transpose();
  }
  EXPECT_EQ(planner.plan(ball).status, PlanStatus::UnknownCategory);
  EXPECT_THROW(Planner(TemplateDatabase(), Robot::fanuc_lr_mate_200id_7l()), std::invalid_argument);
}

TEST(Planner, FallsBackToARunnerUpTemplateThatAlsoFits) {
  // The best fit (an exact bar) has no taught grasp; a 10 % longer bar of another category fits
  // within the unknown threshold too and carries one.
  TemplateDatabase db;
  db.add(bar_template("bar", "bar_plain", 1200, 11, {}));
  db.add(bar_template("long_bar", "bar_taught", 1200, 12, {top_grasp()}, 0.132));
  const Cloud obj = bar(1500, 13);
  const Cloud nrm = bar_normals(obj);

  const Planner planner(db, Robot::fanuc_lr_mate_200id_7l(), cell_config());
  const GraspPlan plan = planner.plan(obj, &nrm);
  ASSERT_TRUE(plan.ok()) << plan.message;
  EXPECT_EQ(plan.recognition.template_index, 0);
  EXPECT_EQ(plan.category, "bar");  // the recognised category is reported as it is
  EXPECT_EQ(plan.template_index, 1);
  EXPECT_LE(plan.recognition.scores[1].normalized_score, planner.config().recognition.unknown_threshold);
  EXPECT_NE(plan.message.find("runner-up template 'bar_taught'"), std::string::npos) << plan.message;
  ASSERT_EQ(plan.candidates.size(), 1u);
  EXPECT_EQ(plan.candidates[0].transferred.source_name, "middle");
  EXPECT_NE(to_json(plan).find("\"template_index\": 1"), std::string::npos);

  PlannerConfig strict = cell_config();
  strict.template_fallbacks = 0;
  strict.sample_on_failure = false;  // no sampled grasp in its place either
  const GraspPlan none = Planner(db, Robot::fanuc_lr_mate_200id_7l(), strict).plan(obj, &nrm);
  EXPECT_EQ(none.status, PlanStatus::NoValidGrasp) << none.message;
  EXPECT_EQ(none.template_index, 0);
  EXPECT_NE(none.message.find("no taught grasp"), std::string::npos) << none.message;

  strict.template_fallbacks = -1;
  EXPECT_THROW(Planner(db, Robot::fanuc_lr_mate_200id_7l(), strict), std::invalid_argument);
}

TEST(Planner, RefinesTheTransferredGraspsWhenNoneIsExecutable) {
  // The taught grasp turned 35 degrees about its approach axis: its closing axis meets the bar's
  // side faces outside the friction cone (atan 0.5 = 26.6 degrees), so no transferred pose passes.
  Grasp turned = top_grasp();
  turned.pose.linear() =
      turned.pose.linear() * Eigen::AngleAxisd(35.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  TemplateDatabase db;
  db.add(bar_template("bar", "bar_a", 1500, 21, {turned}));
  const Cloud obj = bar(1500, 22);
  const Cloud nrm = bar_normals(obj);

  PlannerConfig off = cell_config();
  ASSERT_TRUE(off.pose_refinement.fallback);
  ASSERT_FALSE(off.pose_refinement.enabled);
  off.pose_refinement.fallback = false;
  off.sample_on_failure = false;  // no sampled grasp in its place either
  const GraspPlan none = Planner(db, Robot::fanuc_lr_mate_200id_7l(), off).plan(obj, &nrm);
  EXPECT_EQ(none.status, PlanStatus::NoValidGrasp) << none.message;
  EXPECT_FALSE(none.refined_as_fallback);
  ASSERT_EQ(none.candidates.size(), 1u);
  EXPECT_EQ(none.candidates[0].quality.status, QualityStatus::OutsideFrictionCone);

  // The fallback (default) turns it back by the grid's bound: 20 degrees, inside the cone.
  const Planner planner(db, Robot::fanuc_lr_mate_200id_7l(), cell_config());
  const GraspPlan plan = planner.plan(obj, &nrm);
  ASSERT_TRUE(plan.ok()) << plan.message;
  EXPECT_TRUE(plan.refined_as_fallback);
  const CandidateGrasp& c = plan.candidates[static_cast<std::size_t>(plan.chosen)];
  EXPECT_TRUE(c.pose_refinement.moved);
  EXPECT_EQ(c.pose_refinement.transferred_quality.status, QualityStatus::OutsideFrictionCone);
  EXPECT_NEAR(std::abs(c.pose_refinement.rotation), planner.config().pose_refinement.max_rotation, 1e-9);
  EXPECT_DOUBLE_EQ(c.pose_refinement.tilt, 0.0);  // tilt_steps 1: the transferred tilt is kept
  EXPECT_TRUE(c.quality.ok());
  EXPECT_LT(std::max(c.quality.cone_angles(0), c.quality.cone_angles(1)), std::atan(0.5));
  EXPECT_NE(plan.message.find("no transferred pose was executable"), std::string::npos) << plan.message;
  EXPECT_NE(to_json(plan).find("\"refined_as_fallback\": true"), std::string::npos);
}

// The object's own cut (PlannerConfig::local_cut) may not take in what the scene's segmentation
// gave another object: here the scene's box is split in two halves (as a scene segmentation with
// more context, an occluder outside the cut, might keep two touching parts apart); the box's cut
// holds both halves, so it is refused and the scene's half stands. Unsplit, the cut is the box.
TEST(LocalCut, TakesInNoOtherObjectOfTheScene) {
  using namespace perception_scenes;
  const Synthetic s = tabletop();
  perception::SegmentationConfig c;
  c.viewpoint = Eigen::Vector3d(0.0, 0.0, 1.0);
  c.outlier_neighbours = 0;
  const perception::SegmentationResult r = perception::segment(s.points, c);
  ASSERT_EQ(r.status, perception::SegmentationStatus::Ok) << r.message;
  ASSERT_EQ(r.objects.size(), 3u);
  const std::optional<Eigen::Vector4d> plane = r.planes.front();
  std::vector<perception::SegmentedObject> split = r.objects;  // the box first (largest)
  perception::SegmentedObject half = split[0], other = split[0];
  half.indices.clear();
  other.indices.clear();
  for (const int i : split[0].indices) (s.points(i, 0) < 0.1 ? half : other).indices.push_back(i);
  ASSERT_GT(half.indices.size(), 300u);
  ASSERT_GT(other.indices.size(), 300u);
  split[0] = half;
  split.push_back(other);

  // Without the scene's owners (the rule before): the half's cut is the whole box.
  const auto loose = detail::local_cut(s.points, half, plane, c, nullptr, nullptr);
  ASSERT_TRUE(loose.has_value());
  EXPECT_EQ(loose->object.indices.size(), r.objects[0].indices.size());
  // With them: refused in its first round, so no cut (the scene's half is planned).
  const std::vector<int> owners = detail::scene_owners(s.points.rows(), split);
  ASSERT_EQ(owners.size(), static_cast<std::size_t>(s.points.rows()));
  EXPECT_EQ(owners[static_cast<std::size_t>(other.indices.front())], 3);
  EXPECT_FALSE(detail::local_cut(s.points, half, plane, c, nullptr, nullptr, &owners, 0).has_value());
  // The unsplit scene: every object's cut is itself, row for row.
  const std::vector<int> whole = detail::scene_owners(s.points.rows(), r.objects);
  for (int k = 0; k < 3; ++k) {
    const auto cut =
        detail::local_cut(s.points, r.objects[static_cast<std::size_t>(k)], plane, c, nullptr, nullptr, &whole, k);
    ASSERT_TRUE(cut.has_value()) << k;
    EXPECT_EQ(cut->object.indices, r.objects[static_cast<std::size_t>(k)].indices) << k;
  }
}
