#include <gtest/gtest.h>
#include <graspxfer/grasping/orientation_search.hpp>
#include <graspxfer/grasping/refinement.hpp>  // the deprecated names (last test)

#include <cmath>

using namespace graspxfer;

namespace {

// Reachable only when the TCP's approach (z) points down within `cone` of -z_base; the "joint
// solution" is the approach direction itself, so a test can tell which pose was solved.
IkFunction downward_ik(double cone, int* calls = nullptr) {
  return [cone, calls](const Eigen::Isometry3d& T) -> std::optional<Eigen::VectorXd> {
    if (calls) ++*calls;
    const Eigen::Vector3d z = T.linear().col(2);
    if (std::acos(std::clamp(-z.z(), -1.0, 1.0)) > cone) return std::nullopt;
    return Eigen::VectorXd(z);
  };
}

Grasp grasp_with(const Eigen::Vector3d& approach, const Eigen::Vector3d& centre, double width,
                 const std::string& name) {
  Grasp g;
  g.name = name;
  g.pose.linear().col(1) = Eigen::Vector3d::UnitY();
  g.pose.linear().col(2) = approach.normalized();
  g.pose.linear().col(0) = g.pose.linear().col(1).cross(g.pose.linear().col(2));
  g.pose.translation() = centre;
  g.width = width;
  return g;
}

// Surface of the box [-0.02, 0.02]^2 x [0, 0.1], 2 mm grid.
Cloud standing_box() {
  std::vector<Eigen::Vector3d> p;
  const int nx = 20, nz = 50;
  for (int i = 0; i <= nx; ++i)
    for (int j = 0; j <= nx; ++j)
      for (int k = 0; k <= nz; ++k)
        if (i == 0 || j == 0 || k == 0 || i == nx || j == nx || k == nz)
          p.emplace_back(-0.02 + 0.002 * i, -0.02 + 0.002 * j, 0.002 * k);
  Cloud c(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i) c.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
  return c;
}

// A bar 100 x 20 x 6 mm lying on the table z = 0: its top and long sides, 2 mm grid.
Cloud flat_bar() {
  std::vector<Eigen::Vector3d> p;
  for (int i = -25; i <= 25; ++i) {
    for (int j = -5; j <= 5; ++j) p.emplace_back(0.002 * i, 0.002 * j, 0.006);
    for (int k = 0; k < 3; ++k)
      for (double y : {-0.01, 0.01}) p.emplace_back(0.002 * i, y, 0.002 * k);
  }
  Cloud bar(static_cast<Eigen::Index>(p.size()), 3);
  for (std::size_t i = 0; i < p.size(); ++i) bar.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
  return bar;
}

// The flat bar with the table z = 0, for the default gripper.
CollisionScene flat_bar_on_the_table() {
  CollisionSceneOptions o;
  o.table_plane = Eigen::Vector4d(0, 0, 1, 0);
  return CollisionScene(flat_bar(), GripperModel{}, o);
}

Eigen::Isometry3d object_on_table() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << 0.5, 0.1, 0.0;
  return T;
}

}  // namespace

TEST(OrientationSearch, SamplesAreOrderedByQuaternionDeviation) {
  const Grasp g = grasp_with(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0.1, 0.2, 0.3), 0.04, "g");
  OrientationSearchOptions o;
  const auto s = orientation_samples(g, o);
  ASSERT_EQ(s.size(), 72u);
  EXPECT_EQ(s[0].angle, 0.0);
  EXPECT_EQ(s[0].deviation, 0.0);
  EXPECT_FALSE(s[0].flipped);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (i > 0) {
      EXPECT_LE(s[i - 1].deviation, s[i].deviation + 1e-12);
    }
    // The centre and the closing axis stay; the deviation is 1 - cos(theta / 2), 1 when flipped.
    EXPECT_LT((s[i].T_object_grasp.translation() - g.pose.translation()).norm(), 1e-15);
    const double sign = s[i].flipped ? -1.0 : 1.0;
    EXPECT_LT((s[i].T_object_grasp.linear().col(1) - sign * g.pose.linear().col(1)).norm(), 1e-12);
    const double expected = s[i].flipped ? 1.0 : 1.0 - std::cos(0.5 * s[i].angle);
    EXPECT_NEAR(s[i].deviation, expected, 1e-12);
  }
  EXPECT_NEAR(s[1].angle, 10.0 * M_PI / 180.0, 1e-12);  // +theta before -theta
  EXPECT_NEAR(s[2].angle, -10.0 * M_PI / 180.0, 1e-12);
  o.include_flipped = false;
  o.num_rotations = 8;
  EXPECT_EQ(orientation_samples(g, o).size(), 8u);
}

TEST(OrientationSearch, PicksTheReachableRotationClosestToTheOriginal) {
  // Approach horizontal (+x): out of reach for an IK that wants it within 35 deg of straight down.
  // Turning by theta about the grasp axis (y) points the approach at sin(theta) (-z) + cos(theta) x,
  // so theta = +60 deg (30 deg from down) is the reachable sample of least deviation.
  const Grasp g = grasp_with(Eigen::Vector3d::UnitX(), Eigen::Vector3d(0.0, 0.0, 0.05), 0.04, "side");
  int calls = 0;
  const OrientationSearchResult r =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(35.0 * M_PI / 180.0, &calls));
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.candidate, 0);
  EXPECT_NEAR(r.angle, M_PI / 3.0, 1e-12);
  EXPECT_FALSE(r.flipped);
  EXPECT_NEAR(r.deviation, 1.0 - std::cos(M_PI / 6.0), 1e-12);
  EXPECT_NEAR(r.cost, r.deviation, 1e-15);
  const Eigen::Vector3d z = r.grasp.pose.linear().col(2);
  EXPECT_NEAR(std::acos(-z.z()), M_PI / 6.0, 1e-9);
  // The joints are the IK's answer for exactly this pose; centre and closing axis kept.
  ASSERT_EQ(r.joints.size(), 3);
  EXPECT_LT((r.joints - r.T_base_tcp.linear().col(2)).norm(), 1e-12);
  EXPECT_LT((r.T_base_grasp.matrix() - (object_on_table() * r.grasp.pose).matrix()).norm(), 1e-12);
  EXPECT_LT((r.grasp.pose.translation() - g.pose.translation()).norm(), 1e-15);
  EXPECT_LT((r.grasp.pose.linear().col(1) - g.pose.linear().col(1)).norm(), 1e-12);
  // Visited in deviation order: 0, +-10, ..., +-50, then +60: 12 IK calls, stopped there.
  EXPECT_EQ(calls, 12);
  EXPECT_EQ(r.ik_calls, 12);
  ASSERT_EQ(r.candidates.size(), 1u);
  EXPECT_EQ(r.candidates[0].samples_evaluated, 12);
  EXPECT_EQ(r.candidates[0].ik_failures, 11);
  EXPECT_TRUE(r.candidates[0].reason.empty());

  // Exhaustive evaluation gives the same choice and a full cost table.
  OrientationSearchOptions o;
  o.exhaustive = true;
  const OrientationSearchResult e = search_orientations({g}, std::vector<double>{0.5}, object_on_table(),
                                                        downward_ik(35.0 * M_PI / 180.0), nullptr, o);
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e.angle, r.angle, 1e-15);
  EXPECT_EQ(e.candidates[0].samples_evaluated, 72);
  // Reachable: theta in [55, 125] deg -> 60..120 (7 samples), and the flipped ones at the same approach.
  EXPECT_EQ(72 - e.candidates[0].ik_failures, 14);
  const auto& best = e.candidates[0].samples[static_cast<std::size_t>(e.candidates[0].best_sample)];
  EXPECT_NEAR(best.angle, M_PI / 3.0, 1e-12);
}

TEST(OrientationSearch, TcpOffsetIsAppliedBeforeIk) {
  // A TCP frame turned by pi about x: its z is the gripper's -z, so the IK now wants the gripper's
  // approach pointing up; the top-down grasp must turn by 180 deg about its grasp axis (flipping
  // about the approach keeps the approach, so it does not help).
  const Grasp g = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0.0, 0.0, 0.05), 0.04, "top");
  OrientationSearchOptions o;
  o.T_grasp_tcp.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const OrientationSearchResult r =
      search_orientations({g}, std::vector<double>{0.3}, Eigen::Isometry3d::Identity(), downward_ik(0.1), nullptr, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(std::abs(r.angle), M_PI, 1e-12);
  EXPECT_LT((r.T_base_tcp.matrix() - (r.T_base_grasp * o.T_grasp_tcp).matrix()).norm(), 1e-12);
}

TEST(OrientationSearch, SkipsACollidingCandidateAndTakesTheNext) {
  const CollisionScene scene(standing_box());
  // Best quality: closing to 2 cm inside a 4 cm box, so the fingers are inside it at every
  // rotation about the grasp axis. Next: a top-down grasp of the box's top, 4 cm wide.
  const Grasp inside = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.05), 0.02, "inside");
  const Grasp top = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.09), 0.04, "top");
  const Grasp rejected = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.09), 0.04, "rejected");
  int calls = 0;
  const OrientationSearchResult r = search_orientations({top, inside, rejected}, std::vector<double>{0.4, 0.9, -1.0},
                                                        object_on_table(), downward_ik(0.6, &calls), &scene);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.candidate, 0);
  EXPECT_EQ(r.grasp.name, "top");
  EXPECT_EQ(r.angle, 0.0);
  ASSERT_EQ(r.candidates.size(), 2u);  // tried in quality order, stopped at the feasible one
  const CandidateReport& first = r.candidates[0];
  EXPECT_EQ(first.index, 1);
  EXPECT_FALSE(first.feasible);
  EXPECT_EQ(first.samples_evaluated, 72);
  EXPECT_EQ(first.collisions, 72);
  EXPECT_EQ(first.ik_failures, 0);  // never asked: every sample collides
  EXPECT_NE(first.reason.find("72 in collision"), std::string::npos) << first.reason;
  EXPECT_EQ(calls, 1);  // only the top grasp's first sample reached IK
}

TEST(OrientationSearch, ReportsReasonsWhenNothingIsFeasible) {
  const CollisionScene scene(standing_box());
  const Grasp inside = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.05), 0.02, "inside");
  const Grasp top = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.09), 0.04, "top");
  const IkFunction never = [](const Eigen::Isometry3d&) -> std::optional<Eigen::VectorXd> { return std::nullopt; };
  GraspQuality bad;
  bad.status = QualityStatus::TooWide;
  bad.reason = "contacts 0.1 apart";
  GraspQuality good;
  good.status = QualityStatus::Ok;
  good.isotropy = 0.7;
  GraspQuality fine = good;
  fine.isotropy = 0.6;
  const OrientationSearchResult r = search_orientations({inside, top, top}, std::vector<GraspQuality>{good, fine, bad},
                                                        object_on_table(), never, &scene);
  EXPECT_EQ(r.status, OrientationSearchStatus::NoneFeasible);
  EXPECT_FALSE(r.ok());
  EXPECT_STREQ(to_string(r.status), "none_feasible");
  EXPECT_NE(r.message.find("2 searched"), std::string::npos) << r.message;
  ASSERT_EQ(r.candidates.size(), 3u);
  EXPECT_EQ(r.candidates[0].index, 0);
  EXPECT_EQ(r.candidates[0].collisions, 72);
  EXPECT_EQ(r.candidates[1].index, 1);
  EXPECT_EQ(r.candidates[1].collisions + r.candidates[1].ik_failures, 72);
  EXPECT_GT(r.candidates[1].ik_failures, 0);
  EXPECT_NE(r.candidates[1].reason.find("unreachable"), std::string::npos);
  EXPECT_TRUE(r.candidates[2].skipped);
  EXPECT_NE(r.candidates[2].reason.find("too_wide"), std::string::npos) << r.candidates[2].reason;
  EXPECT_EQ(r.candidate, -1);

  // Nothing to search at all.
  const OrientationSearchResult none = search_orientations({top}, std::vector<double>{-1.0}, object_on_table(), never);
  EXPECT_EQ(none.status, OrientationSearchStatus::NoCandidates);
  EXPECT_TRUE(none.candidates[0].skipped);
  EXPECT_EQ(search_orientations({}, std::vector<double>{}, object_on_table(), never).status,
            OrientationSearchStatus::NoCandidates);
}

TEST(OrientationSearch, BacksOffAlongTheApproachToClearTheTableUnderAFlatPart) {
  // A bar 100 x 20 x 6 mm lying on the table z = 0 (its top and long sides, 2 mm grid), grasped
  // from above across its width with the grasp centre 3.5 mm above the table: the fingertips
  // (10 mm past the centre) would be 6.5 mm into the table at every orientation, so the gripper is
  // drawn back 7 mm (1 mm steps), where its tips are 0.5 mm above the table.
  const CollisionScene scene = flat_bar_on_the_table();
  const Grasp g = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.0035), 0.03, "across");
  ASSERT_TRUE(scene.collides(g.pose, g.width));

  const OrientationSearchResult r =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.angle, 0.0);
  EXPECT_NEAR(r.backoff, 0.007, 1e-12);
  EXPECT_NEAR(r.grasp.pose.translation().z(), 0.0035 + 0.007, 1e-12);  // drawn back along -approach = up
  EXPECT_NEAR(r.T_base_grasp.translation().z(), 0.0035 + 0.007, 1e-12);
  EXPECT_LT((r.grasp.pose.linear() - g.pose.linear()).norm(), 1e-12);
  EXPECT_EQ(r.candidates[0].backed_off, 1);
  EXPECT_EQ(r.candidates[0].samples[0].backoff, r.backoff);
  EXPECT_FALSE(scene.collides(r.grasp.pose, g.width));
  EXPECT_NE(r.message.find("backed off 7 mm"), std::string::npos) << r.message;

  // The fingertips must still reach 5 mm past the centre: at most 5 mm back, not enough.
  OrientationSearchOptions o;
  o.min_tip_reach = 0.005;
  const OrientationSearchResult shallow =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene, o);
  EXPECT_EQ(shallow.status, OrientationSearchStatus::NoneFeasible);
  EXPECT_EQ(shallow.candidates[0].collisions, 72);
  EXPECT_EQ(shallow.candidates[0].backed_off, 0);
  EXPECT_NEAR(shallow.candidates[0].samples[0].backoff, 0.005, 1e-12);  // the last depth tried
  EXPECT_NE(shallow.candidates[0].reason.find("0 freed by backing off"), std::string::npos)
      << shallow.candidates[0].reason;
  // No backoff search at all.
  o = {};
  o.backoff_step = 0.0;
  EXPECT_EQ(search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene, o).status,
            OrientationSearchStatus::NoneFeasible);
}

TEST(OrientationSearch, ATurnAtFullDepthIsPreferredToABackedOffGrasp) {
  // A grasp across the top of the standing box, 5 mm below its top, from above; a 2 mm keep-out
  // cube next to the +y fingertip (10 mm along x, 9 mm below the centre) blocks the grasp as
  // given and the turns of 10 degrees, and a 2 mm backoff frees it. Backing off holds the part with
  // the ends of the pads, so every turn at full depth is searched first: the 20-degree turn is free.
  CollisionSceneOptions copt;
  copt.table_plane = Eigen::Vector4d(0, 0, 1, 0);
  KeepOutBox cube;
  cube.center = Eigen::Vector3d(0.010, 0.03, 0.086);
  cube.extents = Eigen::Vector3d(0.002, 0.02, 0.002);
  copt.keep_out = {cube};
  const CollisionScene scene(standing_box(), GripperModel{}, copt);
  const Grasp g = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.095), 0.04, "top");
  ASSERT_TRUE(scene.collides(g.pose, g.width));
  const IkFunction any = [](const Eigen::Isometry3d&) -> std::optional<Eigen::VectorXd> {
    return Eigen::VectorXd::Zero(6);
  };
  OrientationSearchOptions backed;
  backed.prefer_full_depth = false;
  const OrientationSearchResult before =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), any, &scene, backed);
  ASSERT_TRUE(before.ok()) << before.message;
  EXPECT_EQ(before.angle, 0.0);
  EXPECT_NEAR(before.backoff, 0.002, 1e-12);
  const OrientationSearchResult r = search_orientations({g}, std::vector<double>{0.5}, object_on_table(), any, &scene);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NEAR(std::abs(r.angle), 20.0 * M_PI / 180.0, 1e-12);
  EXPECT_EQ(r.backoff, 0.0);
  EXPECT_EQ(r.candidates[0].samples_evaluated, 4);  // 0, +-10 (in collision), then the 20-degree turn
  EXPECT_EQ(r.candidates[0].backed_off, 0);
  EXPECT_FALSE(scene.collides(r.grasp.pose, g.width));
  EXPECT_NEAR((r.grasp.pose.translation() - g.pose.translation()).norm(), 0.0, 1e-12);  // the contacts stay
  // Where no turn is free at full depth, backing off still follows (the flat bar of the test above
  // is the same either way).
  const CollisionScene bar = flat_bar_on_the_table();
  const Grasp across = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.0035), 0.03, "across");
  const OrientationSearchResult low =
      search_orientations({across}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &bar);
  ASSERT_TRUE(low.ok()) << low.message;
  EXPECT_NEAR(low.backoff, 0.007, 1e-12);
}

TEST(OrientationSearch, BackingOffAfterFullDepthRepeatsNoCheck) {
  // A grasp over the flat bar with its fingertips 0.5 mm above the table: free as given, but its
  // IK fails (the arm here reaches no pose within 1 degree of straight down); its first turns tilt
  // a fingertip into the table. No turn is feasible at full depth, so the search backs off. The
  // second pass takes what the first found for the samples that were free at the grasp (they fail
  // as before) and backs the others off from the first step: its report is that of the search that
  // backs off at once, and the only IK calls beyond the full-depth pass are the backed-off samples'.
  const CollisionScene bar = flat_bar_on_the_table();
  const double tip = GripperModel{}.finger_tip;
  const Grasp over = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, tip + 0.0005), 0.03, "over");
  ASSERT_FALSE(bar.collides(over.pose, over.width));
  int calls = 0;
  const IkFunction not_straight_down = [&](const Eigen::Isometry3d& T) -> std::optional<Eigen::VectorXd> {
    ++calls;
    const double tilt = std::acos(std::clamp(-T.linear().col(2).z(), -1.0, 1.0));
    if (tilt < M_PI / 180.0 || tilt > 0.6) return std::nullopt;
    return Eigen::VectorXd(T.linear().col(2));
  };
  auto run = [&](const OrientationSearchOptions& o) {
    calls = 0;
    OrientationSearchResult r =
        search_orientations({over}, std::vector<double>{0.5}, object_on_table(), not_straight_down, &bar, o);
    EXPECT_EQ(r.ik_calls, calls);
    return r;
  };
  OrientationSearchOptions at_once;
  at_once.prefer_full_depth = false;
  OrientationSearchOptions full_only;
  full_only.backoff_step = 0.0;
  const OrientationSearchResult a = run(at_once), f = run(full_only), r = run(OrientationSearchOptions{});
  ASSERT_TRUE(a.ok() && r.ok()) << a.message << " / " << r.message;
  ASSERT_EQ(f.status, OrientationSearchStatus::NoneFeasible);
  EXPECT_GT(f.ik_calls, 0);  // the grasp as given (and any turn free at full depth) was tried
  EXPECT_GT(r.backoff, 0.0);
  EXPECT_EQ(r.angle, a.angle);
  EXPECT_EQ(r.backoff, a.backoff);
  const CandidateReport &ra = a.candidates[0], &rr = r.candidates[0];
  EXPECT_EQ(rr.samples_evaluated, ra.samples_evaluated);
  EXPECT_EQ(rr.collisions, ra.collisions);
  EXPECT_EQ(rr.backed_off, ra.backed_off);
  EXPECT_EQ(rr.ik_failures, ra.ik_failures);
  EXPECT_EQ(rr.best_sample, ra.best_sample);
  EXPECT_EQ(r.ik_calls, f.ik_calls + rr.backed_off);
  EXPECT_LT(r.ik_calls, f.ik_calls + a.ik_calls);  // what searching both passes afresh would call
}

TEST(OrientationSearch, BackingOffKeepsThePadsOnThePart) {
  // The bar of the test above (6 mm tall), grasped 4 mm above the table with the closing axis
  // tilted 6 degrees out of the table plane, as a one-view registration leaves a flat part: the
  // lower finger needs a long backoff, until the pads hold the bar by its top edges only. With
  // min_pad_cover c the backoff stays within tip - lo - c (hi - lo), [lo, hi] the bar's extent
  // along the approach between the pads.
  const CollisionScene scene = flat_bar_on_the_table();
  Grasp g = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.004), 0.03, "tilted");
  g.pose.linear() =
      g.pose.linear() * Eigen::AngleAxisd(6.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector2d span = scene.pad_span(g.pose, g.width);
  ASSERT_TRUE(span.allFinite());
  const double t6 = 6.0 * M_PI / 180.0;  // the bar's 6 x 20 mm section seen along the tilted approach
  EXPECT_NEAR(span(1) - span(0), 0.006 * std::cos(t6) + 0.02 * std::sin(t6), 1e-9);
  const double tip = GripperModel{}.finger_tip;
  auto bound = [&](double c) { return tip - span(0) - c * (std::min(span(1), tip) - span(0)); };

  OrientationSearchOptions free_pads;
  free_pads.min_pad_cover = 0.0;
  const OrientationSearchResult loose =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene, free_pads);
  ASSERT_TRUE(loose.ok()) << loose.message;
  const OrientationSample& s0 = loose.candidates[0].samples[0];
  ASSERT_FALSE(s0.collides);
  ASSERT_GT(s0.backoff, bound(0.5));   // this far back the pads cover under half of the bar
  ASSERT_LE(s0.backoff, bound(0.25));  // but more than a quarter of it
  const OrientationSearchResult held =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene);
  const OrientationSample& h0 = held.candidates[0].samples[0];
  EXPECT_TRUE(h0.collides);
  EXPECT_NEAR(h0.backoff, bound(0.5), 1e-9);  // the last depth tried lands on the bound
  OrientationSearchOptions quarter;
  quarter.min_pad_cover = 0.25;
  const OrientationSearchResult q =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene, quarter);
  ASSERT_TRUE(q.ok()) << q.message;
  EXPECT_EQ(q.candidates[0].samples[0].backoff, s0.backoff);
  EXPECT_THROW(search_orientations({g}, std::vector<double>{0.5}, object_on_table(), downward_ik(0.6), &scene,
                                   [] {
                                     OrientationSearchOptions b;
                                     b.min_pad_cover = 1.5;
                                     return b;
                                   }()),
               std::invalid_argument);
}

TEST(OrientationSearch, AnOrientationWhoseApproachStartsInTheTableIsNotTaken) {
  // A side grasp of the standing box whose approach rises 10 degrees onto it, 55 mm up: free at
  // the grasp, but 50 mm back along the approach the palm is below the table. With the approach
  // checked the search turns the gripper about the grasp axis until the approach descends.
  CollisionSceneOptions copt;
  copt.table_plane = Eigen::Vector4d(0, 0, 1, 0);
  const CollisionScene scene(standing_box(), GripperModel{}, copt);
  const double rise = 10.0 * M_PI / 180.0;
  const Grasp g =
      grasp_with(Eigen::Vector3d(-std::cos(rise), 0.0, std::sin(rise)), Eigen::Vector3d(0.02, 0, 0.055), 0.04, "side");
  ASSERT_FALSE(scene.collides(g.pose, g.width));
  ASSERT_TRUE(scene.collides(g.pose, g.width, 0.05));
  const IkFunction any = [](const Eigen::Isometry3d&) -> std::optional<Eigen::VectorXd> {
    return Eigen::VectorXd::Zero(6);
  };
  OrientationSearchOptions unchecked;
  unchecked.approach_distance = 0.0;
  const OrientationSearchResult as_before =
      search_orientations({g}, std::vector<double>{0.5}, object_on_table(), any, &scene, unchecked);
  ASSERT_TRUE(as_before.ok());
  EXPECT_EQ(as_before.angle, 0.0);
  const OrientationSearchResult r = search_orientations({g}, std::vector<double>{0.5}, object_on_table(), any, &scene);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_NE(r.angle, 0.0);
  EXPECT_GE(r.candidates[0].approach_collisions, 1);
  EXPECT_TRUE(r.candidates[0].samples[0].approach_blocked);
  EXPECT_TRUE(r.candidates[0].samples[0].collides);
  EXPECT_LE(r.grasp.pose.linear().col(2).z(), 1e-9);  // the chosen approach does not rise
  EXPECT_FALSE(scene.collides(r.grasp.pose, g.width, 0.05));
}

TEST(OrientationSearch, RejectsInvalidInput) {
  const Grasp g = grasp_with(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, 0.09), 0.04, "g");
  EXPECT_THROW(search_orientations({g}, std::vector<double>{}, object_on_table(), downward_ik(1.0)),
               std::invalid_argument);
  EXPECT_THROW(search_orientations({g}, std::vector<double>{1.0}, object_on_table(), IkFunction{}),
               std::invalid_argument);
  OrientationSearchOptions o;
  o.infeasible_cost = 0.5;
  EXPECT_THROW(search_orientations({g}, std::vector<double>{1.0}, object_on_table(), downward_ik(1.0), nullptr, o),
               std::invalid_argument);
  o = {};
  o.num_rotations = 0;
  EXPECT_THROW(orientation_samples(g, o), std::invalid_argument);
  o = {};
  o.backoff_step = -0.001;
  EXPECT_THROW(orientation_samples(g, o), std::invalid_argument);
}

// The names before 0.2's rename still compile (deprecated) and are the same types and function.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
TEST(OrientationSearch, TheOldNamesAreDeprecatedAliases) {
  static_assert(std::is_same_v<RefinementOptions, OrientationSearchOptions>);
  static_assert(std::is_same_v<RefinementResult, OrientationSearchResult>);
  static_assert(std::is_same_v<RefinementStatus, OrientationSearchStatus>);
  Grasp g;
  g.pose = Eigen::Isometry3d::Identity();
  g.width = 0.03;
  RefinementOptions o;
  o.num_rotations = 8;
  const RefinementResult old =
      refine_orientation({g}, std::vector<double>{1.0}, Eigen::Isometry3d::Identity(), downward_ik(0.3), nullptr, o);
  const OrientationSearchResult now =
      search_orientations({g}, std::vector<double>{1.0}, Eigen::Isometry3d::Identity(), downward_ik(0.3), nullptr, o);
  EXPECT_EQ(old.status, now.status);
  EXPECT_EQ(old.angle, now.angle);
}
#pragma GCC diagnostic pop
