#include <gtest/gtest.h>
#include <graspxfer/robot/kinematics.hpp>

#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

using namespace graspxfer;

namespace {

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd q(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) q(i++) = x;
  return q;
}

double pose_diff(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// One joint of a test chain written as URDF.
struct JointSpec {
  std::string type;  // revolute, continuous, prismatic, fixed, planar
  std::string xyz, rpy, axis;
  double lower, upper;
};

std::string chain_urdf(const std::vector<JointSpec>& joints, const std::string& extra = "") {
  std::ostringstream s;
  s << "<robot name='test_arm'><link name='base'/>";
  for (std::size_t i = 0; i < joints.size(); ++i) s << "<link name='l" << i + 1 << "'/>";
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointSpec& j = joints[i];
    s << "<joint name='j" << i + 1 << "' type='" << j.type << "'><parent link='"
      << (i ? "l" + std::to_string(i) : "base") << "'/><child link='l" << i + 1 << "'/><origin xyz='" << j.xyz
      << "' rpy='" << j.rpy << "'/>";
    if (j.type != "fixed") s << "<axis xyz='" << j.axis << "'/>";
    if (j.type == "revolute" || j.type == "prismatic")
      s << "<limit lower='" << j.lower << "' upper='" << j.upper << "' effort='0' velocity='0'/>";
    s << "</joint>";
  }
  s << extra << "</robot>";
  return s.str();
}

// A UR5-like arm (published UR5 link offsets): no spherical wrist, so IK is numeric.
std::string ur5_like() {
  const double h = M_PI / 2;
  std::ostringstream rpy_y;
  rpy_y << "0 " << h << " 0";
  return chain_urdf({{"revolute", "0 0 0.089159", "0 0 0", "0 0 1", -2 * M_PI, 2 * M_PI},
                     {"revolute", "0 0.13585 0", rpy_y.str(), "0 1 0", -2 * M_PI, 2 * M_PI},
                     {"revolute", "0 -0.1197 0.425", "0 0 0", "0 1 0", -M_PI, M_PI},
                     {"revolute", "0 0 0.39225", rpy_y.str(), "0 1 0", -2 * M_PI, 2 * M_PI},
                     {"revolute", "0 0.093 0", "0 0 0", "0 0 1", -2 * M_PI, 2 * M_PI},
                     {"revolute", "0 0 0.09465", "0 0 0", "0 1 0", -2 * M_PI, 2 * M_PI},
                     {"fixed", "0 0.0823 0", "0 0 1.5707963267948966", "", 0, 0}});
}

// A 7-DOF arm with iiwa-like offsets (redundant).
std::string seven_dof() {
  const double a = 170 * M_PI / 180, b = 120 * M_PI / 180, c = 175 * M_PI / 180;
  return chain_urdf({{"revolute", "0 0 0.36", "0 0 0", "0 0 1", -a, a},
                     {"revolute", "0 0 0", "0 0 0", "0 1 0", -b, b},
                     {"revolute", "0 0 0.42", "0 0 0", "0 0 1", -a, a},
                     {"revolute", "0 0 0", "0 0 0", "0 -1 0", -b, b},
                     {"revolute", "0 0 0.4", "0 0 0", "0 0 1", -a, a},
                     {"revolute", "0 0 0", "0 0 0", "0 1 0", -b, b},
                     {"revolute", "0 0 0.126", "0 0 0", "0 0 1", -c, c}});
}

// The FANUC URDF with joint_1 limited to +-0.1 rad.
std::string fanuc_narrow_joint_1() {
  std::string xml = Robot::fanuc_lr_mate_200id_7l_urdf();
  const std::string from = "lower=\"-2.9670597283903604\" upper=\"2.9670597283903604\"";
  const auto pos = xml.find(from);
  EXPECT_NE(pos, std::string::npos);
  xml.replace(pos, from.size(), "lower=\"-0.1\" upper=\"0.1\"");
  return xml;
}

// Fraction of random reachable poses solved; every solution is checked (pose to twice the
// tolerance, i.e. 2e-8 by default, and limits).
double round_trip_rate(const Robot& robot, int n, std::uint64_t seed, const IkOptions& options = {}) {
  std::mt19937_64 rng(seed);
  int solved = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd q = robot.random_configuration(rng);
    const Eigen::Isometry3d T = robot.fk(q);
    const IkResult res = robot.solve_ik(T, std::nullopt, options);
    if (!res.ok()) continue;
    ++solved;
    const double tol = std::max(options.position_tolerance, options.orientation_tolerance);
    EXPECT_LT(pose_diff(robot.fk(res.q), T), 2 * tol) << "pose " << i;
    EXPECT_TRUE(robot.within_limits(res.q)) << "pose " << i << ": " << res.q.transpose();
    EXPECT_LE(res.position_error, options.position_tolerance);
    EXPECT_LE(res.orientation_error, options.orientation_tolerance);
  }
  return static_cast<double>(solved) / n;
}

template <typename F>
std::string config_error(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no ConfigError)";
}

}  // namespace

// ------------------------------------------------------------------ the shipped FANUC model

TEST(KinematicsFanuc, ReferenceForwardKinematics) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  const Eigen::Isometry3d T0 = robot.fk(Eigen::VectorXd::Zero(6));
  EXPECT_LT((T0.translation() - Eigen::Vector3d(0.55, 0, 0.805)).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::Matrix3d R0;
  R0 << 0, 0, 1, 0, -1, 0, 1, 0, 0;
  EXPECT_LT((T0.linear() - R0).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(
      (robot.fk(vec({0.3, -0.4, 0.5, 1.0, -0.7, 2.0})).translation() - Eigen::Vector3d(0.177289, 0.009447, 1.116641))
          .cwiseAbs()
          .maxCoeff(),
      1e-6);
  EXPECT_LT((robot.fk(vec({M_PI / 2, 0, 0, 0, -M_PI / 2, 0})).translation() - Eigen::Vector3d(0.0, 0.47, 0.725))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

TEST(KinematicsFanuc, ReferencesWithFourDecimalJointValues) {
  // The last two references were computed from joint values that it prints rounded to
  // four decimals: they differ from FK of the printed values by up to 2.5e-5 m, and a change of
  // every joint by less than the rounding (5e-5 rad) reproduces them exactly. So they are checked
  // to what the rounding allows, and FK of the printed values against an independent
  // product-of-exponentials evaluation (numpy) to 1e-12.
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  const Eigen::VectorXd qa = vec({0.8127, -0.5917, -1.0194, -3.2065, 1.3669, 5.1868});
  const Eigen::VectorXd qb = vec({2.1209, -1.6017, 2.3822, -2.1511, 1.5847, 0.521});
  EXPECT_LT((robot.fk(qa).translation() - Eigen::Vector3d(0.122527, 0.136812, 0.475002)).cwiseAbs().maxCoeff(), 3e-5);
  EXPECT_LT((robot.fk(qb).translation() - Eigen::Vector3d(0.410023, -0.540673, 0.009711)).cwiseAbs().maxCoeff(), 3e-5);
  EXPECT_LT(
      (robot.fk(qa).translation() - Eigen::Vector3d(0.12252723412586822, 0.13679798866696946, 0.47498255826618224))
          .cwiseAbs()
          .maxCoeff(),
      1e-12);
  EXPECT_LT((robot.fk(qb).translation() - Eigen::Vector3d(0.41004317326698214, -0.5406763524344188, 0.0097355350987483))
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

TEST(KinematicsFanuc, ModelDescription) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  EXPECT_EQ(robot.dof(), 6);
  EXPECT_EQ(robot.name(), "fanuc_lrmate200id7l");
  EXPECT_EQ(robot.base_link(), "base_link");
  EXPECT_EQ(robot.tip_link(), "tool0");
  EXPECT_EQ(robot.joint_names(),
            (std::vector<std::string>{"joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"}));
  const double d = M_PI / 180;
  EXPECT_LT(
      (robot.lower_limits() - vec({-170 * d, -100 * d, -70 * d, -190 * d, -125 * d, -360 * d})).cwiseAbs().maxCoeff(),
      1e-15);
  EXPECT_LT((robot.upper_limits() - vec({170 * d, 145 * d, 213 * d, 190 * d, 125 * d, 360 * d})).cwiseAbs().maxCoeff(),
            1e-15);
  EXPECT_TRUE(robot.has_analytic_ik());
  // tool0 and flange share their origin.
  const Robot flange = Robot::from_urdf_string(Robot::fanuc_lr_mate_200id_7l_urdf(), "base_link", "flange");
  const Eigen::VectorXd q = robot.random_configuration(7);
  EXPECT_LT((flange.fk(q).translation() - robot.fk(q).translation()).norm(), 1e-12);
}

TEST(KinematicsFanuc, EmbeddedUrdfIsTheShippedFile) {
  const std::string path = std::string(GRASPXFER_SOURCE_DATA_DIR) + "/robots/fanuc_lrmate200id7l.urdf";
  EXPECT_EQ(read_text(path), Robot::fanuc_lr_mate_200id_7l_urdf());
  const Robot from_file = Robot::from_urdf(path, "base_link", "tool0");
  const Robot builtin = Robot::fanuc_lr_mate_200id_7l();
  for (std::uint64_t s = 0; s < 10; ++s) {
    const Eigen::VectorXd q = builtin.random_configuration(s);
    EXPECT_LT(pose_diff(from_file.fk(q), builtin.fk(q)), 1e-15);
  }
}

// ------------------------------------------------------------------ FK input

TEST(KinematicsFk, RejectsBadJointVectors) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  EXPECT_THROW(robot.fk(Eigen::VectorXd::Zero(5)), std::invalid_argument);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q(2) = std::nan("");
  try {
    robot.fk(q);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint_3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(robot.within_limits(Eigen::VectorXd::Zero(7)), std::invalid_argument);
}

TEST(KinematicsFk, EvaluatesConfigurationsOutsideTheLimits) {
  // Documented choice: fk is pure geometry; within_limits tells whether q is allowed.
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  const Eigen::VectorXd q = vec({3.5, 0, 0, 0, 0, 0});  // joint_1 beyond 170 deg
  EXPECT_FALSE(robot.within_limits(q));
  EXPECT_TRUE(robot.within_limits(Eigen::VectorXd::Zero(6)));
  const Eigen::Isometry3d T = robot.fk(q);
  EXPECT_NEAR(T.translation().x(), 0.55 * std::cos(3.5), 1e-12);
  EXPECT_NEAR(T.translation().y(), 0.55 * std::sin(3.5), 1e-12);
}

TEST(KinematicsFk, ToolCentrePointOffset) {
  Robot robot = Robot::fanuc_lr_mate_200id_7l();
  const Robot plain = robot;
  Eigen::Isometry3d T_tip_tcp = Eigen::Isometry3d::Identity();
  T_tip_tcp.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T_tip_tcp.translation() = Eigen::Vector3d(0.01, -0.02, 0.15);
  robot.set_T_tip_tcp(T_tip_tcp);
  EXPECT_EQ(pose_diff(plain.T_tip_tcp(), Eigen::Isometry3d::Identity()), 0.0);  // copies own their TCP
  std::mt19937_64 rng(3);
  for (int i = 0; i < 20; ++i) {
    const Eigen::VectorXd q = robot.random_configuration(rng);
    EXPECT_LT(pose_diff(robot.fk(q), plain.fk(q) * T_tip_tcp), 1e-14);
  }
  EXPECT_EQ(round_trip_rate(robot, 300, 5), 1.0);
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.linear()(0, 0) = 2.0;
  EXPECT_THROW(robot.set_T_tip_tcp(bad), std::invalid_argument);
}

// ------------------------------------------------------------------ IK

TEST(KinematicsIk, AnalyticRoundTrips) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  EXPECT_GE(round_trip_rate(robot, 3000, 11), 0.999);
  const IkResult res = robot.solve_ik(robot.fk(robot.random_configuration(4)));
  EXPECT_TRUE(res.ok());
  EXPECT_EQ(res.method, IkMethod::Analytic);
  EXPECT_GE(res.solutions, 1);
  EXPECT_LE(res.solutions, 8);
}

TEST(KinematicsIk, PrefersTheSeedsBranch) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  std::mt19937_64 rng(21);
  int flips = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::VectorXd q = robot.random_configuration(rng);
    const Eigen::Isometry3d T = robot.fk(q);
    const auto back = robot.ik(T, q);
    ASSERT_TRUE(back.has_value());
    EXPECT_LT((*back - q).cwiseAbs().maxCoeff(), 1e-8);
    // The wrist flip (q4 + pi, -q5, q6 + pi) reaches the same pose (axes 4 and 6 coincide at q5 = 0).
    Eigen::VectorXd flip = q;
    flip(3) += flip(3) > 0 ? -M_PI : M_PI;
    flip(4) = -flip(4);
    flip(5) += flip(5) > 0 ? -M_PI : M_PI;
    ASSERT_TRUE(robot.within_limits(flip));
    EXPECT_LT(pose_diff(robot.fk(flip), T), 1e-12);
    const auto other = robot.ik(T, flip);
    ASSERT_TRUE(other.has_value());
    EXPECT_LT((*other - flip).cwiseAbs().maxCoeff(), 1e-8);
    flips += (*other - q).norm() > 1.0;
  }
  EXPECT_EQ(flips, 200);
}

TEST(KinematicsIk, SingularConfigurations) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  // Wrist singular (q5 = 0): q4 + q6 is all that matters; the seed's q4 is kept.
  for (const Eigen::VectorXd& q : {vec({0, 0, 0, 0, 0, 0}), vec({0.4, 0.2, -0.3, 1.2, 0, -0.5})}) {
    const Eigen::Isometry3d T = robot.fk(q);
    const auto back = robot.ik(T, q);
    ASSERT_TRUE(back.has_value());
    EXPECT_LT(pose_diff(robot.fk(*back), T), 1e-9);
    EXPECT_LT((*back - q).cwiseAbs().maxCoeff(), 1e-6);
  }
  // Shoulder singular: the wrist centre on axis 1 (found by bisection on joint 3); any q1 works.
  auto wrist_x = [&](double q3) {
    const Eigen::Isometry3d T = robot.fk(vec({0, 0.5, q3, 0, 0.3, 0}));
    return (T.translation() - 0.08 * T.linear().col(2)).x();  // tool0 is 0.08 m past the wrist centre
  };
  double lo = 0.5, hi = 3.5;
  ASSERT_LT(wrist_x(hi) * wrist_x(lo), 0.0);
  for (int i = 0; i < 100; ++i) ((wrist_x(lo) < 0) == (wrist_x(0.5 * (lo + hi)) < 0) ? lo : hi) = 0.5 * (lo + hi);
  const Eigen::VectorXd q = vec({0, 0.5, 0.5 * (lo + hi), 0, 0.3, 0});
  const Eigen::Isometry3d T = robot.fk(q);
  Eigen::VectorXd seed = q;
  seed(0) = 1.0;
  const IkResult res = robot.solve_ik(T, seed);
  ASSERT_TRUE(res.ok()) << to_string(res.status);
  EXPECT_LT(pose_diff(robot.fk(res.q), T), 1e-9);
}

TEST(KinematicsIk, UnreachablePosesReturnNothing) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(2.0, 0.0, 0.5);
  EXPECT_FALSE(robot.ik(far).has_value());
  const IkResult res = robot.solve_ik(far);
  EXPECT_EQ(res.status, IkStatus::Unreachable);
  EXPECT_EQ(res.q.size(), 6);
  EXPECT_GT(res.position_error, 1.0);
  // Reachable, but only with joint_1 outside its +-0.1 rad.
  const Robot narrow = Robot::from_urdf_string(fanuc_narrow_joint_1(), "base_link", "tool0");
  const Eigen::Isometry3d T = narrow.fk(vec({1.0, 0.2, 0.1, 0.3, 0.4, 0.5}));
  const IkResult limited = narrow.solve_ik(T);
  EXPECT_EQ(limited.status, IkStatus::JointLimits);
  EXPECT_FALSE(narrow.ik(T).has_value());
}

TEST(KinematicsIk, RejectsBadInput) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  Eigen::Isometry3d T = robot.fk(Eigen::VectorXd::Zero(6));
  EXPECT_THROW(robot.ik(T, Eigen::VectorXd::Zero(3)), std::invalid_argument);
  Eigen::VectorXd nan_seed = Eigen::VectorXd::Zero(6);
  nan_seed(0) = NAN;
  EXPECT_THROW(robot.ik(T, nan_seed), std::invalid_argument);
  IkOptions bad;
  bad.position_tolerance = 0.0;
  EXPECT_THROW(robot.ik(T, std::nullopt, bad), std::invalid_argument);
  T.linear() *= 1.1;
  EXPECT_THROW(robot.ik(T), std::invalid_argument);
  // A seed outside the limits is only a preference.
  EXPECT_TRUE(robot.ik(robot.fk(Eigen::VectorXd::Zero(6)), vec({4, 0, 0, 0, 0, 0})).has_value());
}

TEST(KinematicsIk, NearlySphericalWristFromRoundedAngles) {
  // A URDF written with rounded angles leaves joints 2 and 3 parallel only to about 4e-6 rad: the
  // closed form is still used, as a start that the Newton polish makes exact. A clearly
  // non-parallel joint 3 (0.01 rad) falls back to the numeric solver.
  auto tilted = [](const std::string& rpy) {
    std::string xml = Robot::fanuc_lr_mate_200id_7l_urdf();
    const std::string from = "<origin xyz=\"0 0 0.440\" rpy=\"0 0 0\"/>";
    const auto pos = xml.find(from);
    EXPECT_NE(pos, std::string::npos);
    xml.replace(pos, from.size(), "<origin xyz=\"0 0 0.440\" rpy=\"" + rpy + "\"/>");
    return Robot::from_urdf_string(xml, "base_link", "tool0");
  };
  const Robot rounded = tilted("0 0 0.000004");
  EXPECT_TRUE(rounded.has_analytic_ik());
  EXPECT_GE(round_trip_rate(rounded, 1000, 29), 0.999);
  const Robot skew = tilted("0 0 0.01");
  EXPECT_FALSE(skew.has_analytic_ik());
  IkOptions o;
  o.timeout = 0.05;
  EXPECT_GE(round_trip_rate(skew, 200, 31, o), 0.99);
}

TEST(KinematicsIk, NumericSolverOnTheFanuc) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  IkOptions o;
  o.method = IkMethod::Dls;
  o.timeout = 0.05;
  EXPECT_GE(round_trip_rate(robot, 300, 13, o), 0.99);
}

// A chain the analytic solver does not fit: dof joints, and the numeric solver reaches at least
// 99 % of n random reachable poses (seed) with a 50 ms timeout.
void expect_numeric_ik_only(const Robot& robot, int dof, int n, unsigned seed) {
  EXPECT_EQ(robot.dof(), dof);
  EXPECT_FALSE(robot.has_analytic_ik());
  IkOptions o;
  o.timeout = 0.05;
  EXPECT_GE(round_trip_rate(robot, n, seed, o), 0.99);
}

TEST(KinematicsIk, GeneralChainUr5Like) {
  const Robot robot = Robot::from_urdf_string(ur5_like(), "base", "l7");
  expect_numeric_ik_only(robot, 6, 300, 17);
  IkOptions o;
  IkOptions analytic;
  analytic.method = IkMethod::Analytic;
  EXPECT_THROW(robot.ik(robot.fk(Eigen::VectorXd::Zero(6)), std::nullopt, analytic), std::invalid_argument);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3, 0, 0);
  o.timeout = 0.005;
  const IkResult res = robot.solve_ik(far, std::nullopt, o);
  EXPECT_EQ(res.status, IkStatus::NotConverged);
  EXPECT_EQ(res.method, IkMethod::Dls);
  EXPECT_GT(res.position_error, 1.5);
  EXPECT_TRUE(robot.within_limits(res.q));
}

TEST(KinematicsIk, RedundantSevenDofChain) {
  expect_numeric_ik_only(Robot::from_urdf_string(seven_dof(), "base", "l7"), 7, 200, 19);
}

TEST(KinematicsIk, KdlNewtonRaphsonForComparison) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  IkOptions o;
  o.method = IkMethod::KdlNr;
  // KDL measures the rotation error through acos, which resolves little below 1e-7 rad.
  o.position_tolerance = o.orientation_tolerance = 1e-6;
  std::mt19937_64 rng(23);
  std::normal_distribution<double> noise(0.0, 0.02);
  int solved = 0;
  for (int i = 0; i < 100; ++i) {
    const Eigen::VectorXd q = robot.random_configuration(rng);
    Eigen::VectorXd seed = q;
    for (int j = 0; j < 6; ++j) seed(j) += noise(rng);
    const IkResult res = robot.solve_ik(robot.fk(q), seed, o);
    EXPECT_EQ(res.method, IkMethod::KdlNr);
    if (!res.ok()) continue;
    ++solved;
    EXPECT_LT(pose_diff(robot.fk(res.q), robot.fk(q)), 2e-6);
    EXPECT_TRUE(robot.within_limits(res.q));
  }
  EXPECT_GE(solved, 95);  // from a seed next to the answer Newton-Raphson converges
}

TEST(KinematicsIk, ContinuousJointsWrapTowardsTheSeed) {
  const Robot robot = Robot::from_urdf_string(chain_urdf({{"continuous", "0 0 0", "0 0 0", "0 0 1", 0, 0},
                                                          {"continuous", "0.5 0 0", "0 0 0", "0 0 1", 0, 0},
                                                          {"fixed", "0.4 0 0", "0 0 0", "", 0, 0}}),
                                              "base", "l3");
  EXPECT_TRUE(std::isinf(robot.lower_limits()(0)) && robot.lower_limits()(0) < 0);
  EXPECT_TRUE(std::isinf(robot.upper_limits()(1)) && robot.upper_limits()(1) > 0);
  const Eigen::VectorXd q = vec({0.3, 1.1});
  const Eigen::VectorXd seed = vec({0.3 + 4 * M_PI, 1.1 - 2 * M_PI});
  // A planar 2R arm cannot reach arbitrary 6-D poses, but it reaches its own.
  const auto back = robot.ik(robot.fk(q), seed);
  ASSERT_TRUE(back.has_value());
  EXPECT_LT((*back - seed).cwiseAbs().maxCoeff(), 1e-8);
  for (int i = 0; i < 20; ++i) {
    const Eigen::VectorXd r = robot.random_configuration(static_cast<std::uint64_t>(i));
    EXPECT_TRUE(r.cwiseAbs().maxCoeff() <= M_PI);
  }
}

TEST(KinematicsIk, PrismaticJoint) {
  const Robot robot = Robot::from_urdf_string(chain_urdf({{"prismatic", "0 0 0", "0 0 0", "0 0 1", 0.0, 0.5},
                                                          {"revolute", "0 0 0.2", "0 0 0", "0 0 1", -M_PI, M_PI},
                                                          {"revolute", "0.3 0 0", "0 0 0", "0 1 0", -M_PI, M_PI}}),
                                              "base", "l3");
  EXPECT_EQ(robot.dof(), 3);
  EXPECT_NEAR(robot.fk(vec({0.25, 0, 0})).translation().z(), 0.45, 1e-15);
  const Eigen::VectorXd q = vec({0.3, 0.7, -0.4});
  const auto back = robot.ik(robot.fk(q), q + vec({0.05, 0.1, 0.1}));
  ASSERT_TRUE(back.has_value());
  EXPECT_LT((*back - q).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(KinematicsIk, ConcurrentCallsOnOneRobot) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  const Robot ur5 = Robot::from_urdf_string(ur5_like(), "base", "l7");
  std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>> targets, ur_targets;
  for (std::uint64_t i = 0; i < 100; ++i) {
    targets.push_back(robot.fk(robot.random_configuration(i)));
    ur_targets.push_back(ur5.fk(ur5.random_configuration(i)));
  }
  IkOptions o;
  o.method = IkMethod::Dls;
  o.timeout = 1.0;  // generous, so that the outcome does not depend on the load
  std::vector<Eigen::VectorXd> expected, ur_expected;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    expected.push_back(robot.solve_ik(targets[i]).q);
    ur_expected.push_back(ur5.solve_ik(ur_targets[i], std::nullopt, o).q);
  }
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (std::size_t i = 0; i < targets.size(); ++i) {
        if ((robot.solve_ik(targets[i]).q - expected[i]).norm() > 0) ++mismatches[static_cast<std::size_t>(t)];
        if ((ur5.solve_ik(ur_targets[i], std::nullopt, o).q - ur_expected[i]).norm() > 0)
          ++mismatches[static_cast<std::size_t>(t)];
      }
    });
  for (auto& th : threads) th.join();
  for (int m : mismatches) EXPECT_EQ(m, 0);
}

TEST(KinematicsIk, RandomConfigurations) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  EXPECT_EQ(robot.random_configuration(5), robot.random_configuration(5));
  EXPECT_NE(robot.random_configuration(5), robot.random_configuration(6));
  std::mt19937_64 rng(1);
  Eigen::VectorXd lo = Eigen::VectorXd::Constant(6, 1e9), hi = -lo;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::VectorXd q = robot.random_configuration(rng);
    EXPECT_TRUE(robot.within_limits(q));
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  // The samples cover the ranges (within 1% of each end).
  const Eigen::VectorXd span = robot.upper_limits() - robot.lower_limits();
  EXPECT_LT(((lo - robot.lower_limits()).array() / span.array()).maxCoeff(), 0.01);
  EXPECT_LT(((robot.upper_limits() - hi).array() / span.array()).maxCoeff(), 0.01);
}

// ------------------------------------------------------------------ bad URDFs

TEST(KinematicsUrdf, BadFilesAndChainsNameTheCulprit) {
  const std::string good = Robot::fanuc_lr_mate_200id_7l_urdf();
  auto contains = [](const std::string& msg, const std::string& part) { return msg.find(part) != std::string::npos; };
  std::string m = config_error([] { Robot::from_urdf("/no/such/robot.urdf", "a", "b"); });
  EXPECT_TRUE(contains(m, "/no/such/robot.urdf")) << m;
  m = config_error([] { Robot::from_urdf_string("<robot name='x'><link name='a'>", "a", "b"); });
  EXPECT_TRUE(contains(m, "malformed")) << m;
  m = config_error([&] { Robot::from_urdf_string(good, "base_link", "gripper"); });
  EXPECT_TRUE(contains(m, "unknown tip link 'gripper'") && contains(m, "tool0")) << m;
  m = config_error([&] { Robot::from_urdf_string(good, "world", "tool0"); });
  EXPECT_TRUE(contains(m, "unknown base link 'world'")) << m;
  m = config_error([&] { Robot::from_urdf_string(good, "tool0", "base_link"); });
  EXPECT_TRUE(contains(m, "'base_link' is not below base link 'tool0'")) << m;
  m = config_error([&] { Robot::from_urdf_string(good, "link_3", "link_3"); });
  EXPECT_TRUE(contains(m, "same link")) << m;
  m = config_error([&] { Robot::from_urdf_string(good, "link_6", "tool0"); });
  EXPECT_TRUE(contains(m, "no movable joint")) << m;
  m = config_error(
      [] { Robot::from_urdf_string(chain_urdf({{"revolute", "0 0 0", "0 0 0", "0 0 1", 1.0, -1.0}}), "base", "l1"); });
  EXPECT_TRUE(contains(m, "joint 'j1' has inverted limits")) << m;
  m = config_error([] {
    Robot::from_urdf_string(
        "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/>"
        "<limit lower='nan' upper='1' effort='0' velocity='0'/></joint></robot>",
        "a", "b");
  });
  EXPECT_TRUE(contains(m, "joint [j]")) << m;  // urdfdom's own message, passed on
  m = config_error(
      [] { Robot::from_urdf_string(chain_urdf({{"planar", "0 0 0", "0 0 0", "0 0 1", -1, 1}}), "base", "l1"); });
  EXPECT_TRUE(contains(m, "joint 'j1'") && contains(m, "supported")) << m;
  m = config_error([] {
    Robot::from_urdf_string(
        "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='j' type='continuous'><parent link='a'/><child link='b'/></joint>"
        "<joint name='k' type='continuous'><parent link='b'/><child link='c'/><mimic joint='j'/></joint>"
        "</robot>",
        "a", "c");
  });
  EXPECT_TRUE(contains(m, "joint 'k'") && contains(m, "mimic")) << m;
}

TEST(KinematicsIk, RefusesTolerancesThatMissThePoseAndEverySolvedAnswerReachesIt) {
  const Robot robot = Robot::fanuc_lr_mate_200id_7l();
  const Eigen::VectorXd mid = 0.5 * (robot.lower_limits() + robot.upper_limits());
  const Eigen::Isometry3d T = robot.fk(mid);
  IkOptions loose;
  loose.position_tolerance = 1.0;  // a metre: the answer may miss the pose by 372 mm and say "solved"
  EXPECT_THROW(robot.solve_ik(T, std::nullopt, loose), std::invalid_argument);
  loose = IkOptions{};
  loose.orientation_tolerance = 0.5;
  EXPECT_THROW(robot.solve_ik(T, std::nullopt, loose), std::invalid_argument);
  for (IkMethod method : {IkMethod::Auto, IkMethod::Dls, IkMethod::KdlNr}) {
    IkOptions o;
    o.method = method;
    o.position_tolerance = o.orientation_tolerance = kIkMaxPositionTolerance;
    const IkResult r = robot.solve_ik(T, std::nullopt, o);
    ASSERT_TRUE(r.ok()) << to_string(method);
    const Eigen::Isometry3d reached = robot.fk(r.q);
    EXPECT_LE((reached.translation() - T.translation()).norm(), o.position_tolerance);
    EXPECT_LE(Eigen::AngleAxisd(reached.linear().transpose() * T.linear()).angle(), o.orientation_tolerance + 1e-9);
  }
}
