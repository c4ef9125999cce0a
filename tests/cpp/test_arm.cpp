// The whole arm from C++: the built-in robot's link meshes, FK unchanged, the arm check against the
// table, a keep-out box and scene points, self-collision, and the pick path's continuity.
#include <gtest/gtest.h>
#include <graspxfer/planner/arm.hpp>
#include <graspxfer/robot/kinematics.hpp>

#include <random>

using namespace graspxfer;

namespace {

Eigen::VectorXd q6(double a, double b, double c, double d, double e, double f) {
  Eigen::VectorXd q(6);
  q << a, b, c, d, e, f;
  return q;
}

}  // namespace

TEST(Arm, BuiltInRobotCarriesSevenLinkMeshesAndTheSameFk) {
  const Robot fanuc = Robot::fanuc_lr_mate_200id_7l();
  LinkGeometryOptions bare_options;
  bare_options.load = false;
  const Robot bare = Robot::from_urdf_string(Robot::fanuc_lr_mate_200id_7l_urdf(), "base_link", "tool0", bare_options);
  ASSERT_EQ(fanuc.link_geometry().size(), 7u);
  EXPECT_FALSE(bare.has_link_geometry());
  EXPECT_EQ(fanuc.link_names().size(), 9u);  // base_link, link_1..6, flange, tool0
  std::mt19937_64 rng(5);
  for (int k = 0; k < 20; ++k) {
    const Eigen::VectorXd q = fanuc.random_configuration(rng);
    EXPECT_EQ(fanuc.fk(q).matrix(), bare.fk(q).matrix());  // bit for bit
    EXPECT_LT((fanuc.link_frames(q).back().matrix() - fanuc.fk(q).matrix()).cwiseAbs().maxCoeff(), 1e-14);
  }
  // link_1's frame sits 0.33 m above the base and turns with joint 1 about z.
  const auto frames = fanuc.link_frames(q6(M_PI / 2, 0, 0, 0, 0, 0));
  EXPECT_NEAR(frames[1].translation().z(), 0.33, 1e-15);
  EXPECT_NEAR(frames[2].translation().y(), 0.05, 1e-12);  // joint 2 is 0.05 m along link_1's x, now base y
}

TEST(Arm, SceneFindsTableBoxPointsAndSelfCollision) {
  const Robot fanuc = Robot::fanuc_lr_mate_200id_7l();
  const ArmModel model(fanuc, GripperModel{}, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.15)));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  ArmObstacles table;
  table.table_plane = Eigen::Vector4d(0, 0, 1, 0);
  EXPECT_FALSE(ArmScene(model, table).check(zero).collides);
  ArmObstacles high;
  high.table_plane = Eigen::Vector4d(0, 0, 2, -0.8);  // z = 0.4, not unit
  const ArmCheck c = ArmScene(model, high).check(zero);
  EXPECT_TRUE(c.collides);
  EXPECT_EQ(c.obstacle, "table");
  ArmObstacles box;
  KeepOutBox k;
  k.center = Eigen::Vector3d(0.3, 0.0, 0.8);
  k.extents = Eigen::Vector3d(0.05, 0.3, 0.05);
  box.keep_out.push_back(k);
  const ArmCheck b = ArmScene(model, box).check(zero);
  EXPECT_EQ(b.link, "link_4");
  EXPECT_EQ(b.describe(), "link_4 against the keep_out[0]");
  // A few points entirely inside the forearm's (convex) mesh are found too.
  ArmObstacles inside;
  inside.points.resize(3, 3);
  inside.points << 0.28, 0.0, 0.8, 0.3, 0.0, 0.8, 0.32, 0.0, 0.8;
  EXPECT_EQ(ArmScene(model, inside).check(zero).obstacle, "scene");
  const ArmCheck s = ArmScene(model, ArmObstacles{}).check(q6(-2.02, 2.5, -1.03, 0.65, 0.18, -5.56));
  EXPECT_EQ(s.link + "/" + s.obstacle, "base_link/link_4");
  ArmOptions no_self;
  no_self.self_collision = false;
  EXPECT_FALSE(ArmScene(model, ArmObstacles{}, no_self).check(q6(-2.02, 2.5, -1.03, 0.65, 0.18, -5.56)).collides);
}

TEST(Arm, PickPathIsContinuousAndEndsWhereAsked) {
  const Robot fanuc = Robot::fanuc_lr_mate_200id_7l();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Vector3d(-1, 1, -1).asDiagonal();
  T.translation() = Eigen::Vector3d(0.55, 0.1, 0.25);
  const auto q = fanuc.ik(T);
  ASSERT_TRUE(q);
  const ArmModel model(fanuc, GripperModel{}, Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.15)));
  ArmObstacles cell;
  cell.table_plane = Eigen::Vector4d(0, 0, 1, 0);
  const ArmScene scene(model, cell);
  ArmOptions o;
  o.lift_height = 0.12;
  const ArmPathResult r = arm_path(fanuc, &scene, T, *q, Eigen::Vector3d(0, 0, -1), 0.06, o);
  ASSERT_TRUE(r.ok) << r.reason;
  const ArmTrajectory& t = r.trajectory;
  EXPECT_GE(t.positions.rows(), 6 + 12 + 1);
  EXPECT_NEAR((t.T_base_tcp.front().translation() - Eigen::Vector3d(0.55, 0.1, 0.31)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((t.T_base_tcp.back().translation() - Eigen::Vector3d(0.55, 0.1, 0.37)).norm(), 0.0, 1e-9);
  for (Eigen::Index i = 1; i < t.positions.rows(); ++i)
    EXPECT_LE((t.positions.row(i) - t.positions.row(i - 1)).cwiseAbs().maxCoeff(), o.max_joint_step);
  EXPECT_EQ((t.positions.row(t.grasp_index).transpose() - *q).norm(), 0.0);
  EXPECT_THROW(arm_path(fanuc, &scene, T, *q, Eigen::Vector3d(0, 0, -1), -0.1, o), std::invalid_argument);
  ArmOptions bad;
  bad.path_step = 0.0;
  EXPECT_THROW(check_arm_options(bad, "arm"), std::invalid_argument);
}
