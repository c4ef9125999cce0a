// segment(): the whole pipeline on synthetic tabletops.
#include "perception_scenes.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <vector>

using namespace graspxfer;
using namespace graspxfer::perception;
using namespace perception_scenes;

TEST(Segment, SyntheticTabletopExactMemberships) {
  const Synthetic s = tabletop();
  SegmentationConfig c;
  c.method = ClusterMethod::Dbscan;  // the paper's clustering; LCCP (the default) is compared below
  c.viewpoint = Eigen::Vector3d(0.0, 0.0, 1.0);
  // Statistical outlier removal would trim the sparser rim voxels of a clean scan (tested alone).
  c.outlier_neighbours = 0;
  const SegmentationResult r = segment(s.points, c);
  ASSERT_EQ(r.status, SegmentationStatus::Ok) << r.message;
  ASSERT_EQ(r.objects.size(), 3u);
  ASSERT_EQ(r.planes.size(), 1u);
  EXPECT_LT((r.planes[0] - Eigen::Vector4d(0, 0, 1, 0)).norm(), 1e-9);
  EXPECT_NEAR(r.plane_bands[0], 0.25 * c.plane_distance, 1e-12);  // noise-free: the band's floor
  // Largest first: the box, the big sphere, the small sphere; each exactly its own rows.
  const int order[3] = {1, 0, 2};
  for (int k = 0; k < 3; ++k) {
    const SegmentedObject& o = r.objects[static_cast<std::size_t>(k)];
    EXPECT_EQ(o.indices, rows_with(s.label, order[k])) << k;
    ASSERT_EQ(o.normals.rows(), o.cloud.rows());
    for (Eigen::Index i = 0; i < o.normals.rows(); ++i) {
      ASSERT_NEAR(o.normals.row(i).norm(), 1.0, 1e-9);
      ASSERT_GE(o.normals.row(i).dot(c.viewpoint.transpose() - o.cloud.row(i)), 0.0);
    }
  }
  for (int k = 0; k < 3; ++k) {
    const SegmentedObject& o = r.objects[static_cast<std::size_t>(k)];
    const std::vector<int> truth = rows_with(s.label, order[k]);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const int i : truth) mean += s.points.row(i).transpose() / static_cast<double>(truth.size());
    EXPECT_LT((o.centroid - mean).norm(), 3e-3) << k;  // voxel centroids weigh the surface a little differently
    for (Eigen::Index i = 0; i < o.cloud.rows(); ++i) {
      const Eigen::Vector3d q = o.box.rotation.transpose() * (o.cloud.row(i).transpose() - o.box.center);
      ASSERT_TRUE((q.cwiseAbs() - 0.5 * o.box.extents).maxCoeff() < 1e-9) << k;
    }
  }
  // The visible cap of the 8 cm sphere and the 10 cm long box.
  EXPECT_NEAR(r.objects[1].box.extents.maxCoeff(), 0.08, 0.006);
  EXPECT_GT(r.objects[0].box.extents.maxCoeff(), 0.1 - 0.006);
  EXPECT_LT(r.objects[0].box.extents.maxCoeff(), std::hypot(0.1, 0.07));
  // Step bookkeeping.
  std::vector<std::string> names;
  for (const Step& st : r.steps) names.push_back(st.name);
  EXPECT_EQ(names, (std::vector<std::string>{"input", "crop", "voxel", "plane", "outliers", "clusters", "normals"}));
  EXPECT_EQ(r.steps[0].points, s.points.rows());
  EXPECT_EQ(r.steps[1].points, finite_rows(s.points));
  EXPECT_EQ(r.clusters, 3);  // the floating noise points are DBSCAN noise
  // LCCP finds the same objects; the noise points are tiny segments of their own, which the size
  // limits drop.
  SegmentationConfig l = c;
  l.method = ClusterMethod::Lccp;
  const SegmentationResult rl = segment(s.points, l);
  EXPECT_GT(rl.clusters, 3);
  ASSERT_EQ(rl.objects.size(), 3u);
  for (int k = 0; k < 3; ++k)
    EXPECT_EQ(rl.objects[static_cast<std::size_t>(k)].indices, r.objects[static_cast<std::size_t>(k)].indices);
  EXPECT_GT(r.seconds, 0.0);
}

TEST(Segment, BackgroundSnapshotInsteadOfThePlane) {
  const Synthetic empty = tabletop(false, 5), s = tabletop(true, 6);
  SegmentationConfig c;
  c.viewpoint = Eigen::Vector3d(0.0, 0.0, 1.0);
  c.outlier_neighbours = 0;
  const SegmentationResult r = segment(s.points, c, &empty.points);
  ASSERT_EQ(r.objects.size(), 3u);
  EXPECT_TRUE(r.planes.empty());
  EXPECT_EQ(r.steps[3].name, "background");
  EXPECT_EQ(r.objects[0].indices, rows_with(s.label, 1));
  EXPECT_EQ(r.objects[2].indices, rows_with(s.label, 2));
  // With the workspace cropped to the left half only the big sphere is left.
  c.crop = true;
  c.roi.center = Eigen::Vector3d(-0.15, 0.0, 0.1);
  c.roi.extents = Eigen::Vector3d(0.3, 0.6, 0.3);
  const SegmentationResult left = segment(s.points, c, &empty.points);
  ASSERT_EQ(left.objects.size(), 1u);
  EXPECT_EQ(left.objects[0].indices, rows_with(s.label, 0));
}

TEST(Segment, StatusAndErrors) {
  const Synthetic s = tabletop();
  SegmentationConfig big;
  big.viewpoint = Eigen::Vector3d(0.0, 0.0, 1.0);
  Cloud nan(4, 3);
  nan.setConstant(kNaN);
  const SegmentationResult none = segment(nan);
  EXPECT_EQ(none.status, SegmentationStatus::NoPoints);
  EXPECT_TRUE(none.objects.empty());
  EXPECT_FALSE(none.message.empty());
  big.min_cluster_points = 5000;
  big.max_cluster_points = 10000;
  const SegmentationResult small = segment(s.points, big);
  EXPECT_EQ(small.status, SegmentationStatus::NoObjects);
  EXPECT_EQ(small.clusters, 3);
  SegmentationConfig bad;
  bad.voxel_size = -0.01;
  try {
    segment(s.points, bad);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("voxel_size"), std::string::npos);
  }
  bad = SegmentationConfig();
  bad.max_cluster_points = 1;
  EXPECT_THROW(segment(s.points, bad), std::invalid_argument);
  bad = SegmentationConfig();
  bad.crop = true;  // a zero-size box
  EXPECT_THROW(segment(s.points, bad), std::invalid_argument);
}

// Non-finite rows are missing returns and are skipped; a finite row beyond +-1e9 m is refused by
// every step that takes a scene, naming the row, before it reaches PCL's float32 kd-tree (which
// asserted on the infinity it becomes and aborted the process).
TEST(Segment, ARowBeyondFloatRangeIsRefusedNamingIt) {
  const Synthetic s = tabletop();
  Cloud scene = s.points;
  scene.row(3).setConstant(kNaN);
  EXPECT_NO_THROW(segment(scene));
  scene.row(7) << 0.1, 1e39, 0.2;
  for (const auto& step : std::vector<std::function<void()>>{
           [&] { segment(scene); },
           [&] { segment(s.points, SegmentationConfig(), &scene); },
           [&] { lccp(scene, 0.005, SegmentationConfig()); },
           [&] { voxel_grid(scene, 0.01); },
           [&] { remove_outliers(scene, 8, 1.0); },
           [&] { remove_background(s.points, scene, 0.01); },
       }) {
    try {
      step();
      ADD_FAILURE() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("point 7 is out of range"), std::string::npos) << e.what();
    }
  }
}

TEST(Segment, FlatPartsComeBackFromThePlanesBand) {
  // A 40 x 20 cm table (z = 0, 1 mm noise) under a camera 0.6 m above, with a 3.5 mm thick bar
  // (15 x 2 cm) lying on it: its top is 3.5 sigma above the table, within the removal band
  // (4 sigma), which takes most of it.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::vector<Eigen::Vector3d> pts;
  for (double x = -0.2; x <= 0.2 + 1e-9; x += 0.004)
    for (double y = -0.1; y <= 0.1 + 1e-9; y += 0.004)
      if (!(std::abs(x) <= 0.075 && std::abs(y) <= 0.01)) pts.emplace_back(x, y, noise(rng));
  const auto n_table = static_cast<Eigen::Index>(pts.size());
  for (double x = -0.075; x <= 0.075 + 1e-9; x += 0.004)
    for (double y = -0.01; y <= 0.01 + 1e-9; y += 0.004) pts.emplace_back(x, y, 0.0035 + noise(rng));
  Cloud P(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) P.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  SegmentationConfig c;
  c.viewpoint = Eigen::Vector3d(0.0, 0.0, 0.6);
  c.voxel_size = 0.0;
  c.max_planes = 1;
  const SegmentationResult with = segment(P, c);
  ASSERT_EQ(with.planes.size(), 1u);
  EXPECT_NEAR(with.plane_bands[0], 4.0 * 0.001, 0.0008);
  ASSERT_EQ(with.objects.size(), 1u) << with.message;
  std::size_t bar = 0;
  for (const int i : with.objects[0].indices) bar += i >= n_table;
  EXPECT_GT(static_cast<double>(bar), 0.65 * static_cast<double>(P.rows() - n_table));  // most of the bar (71 %)
  EXPECT_EQ(bar, with.objects[0].indices.size());                                       // and no table
  // Without the low parts only the bar's noisiest top points clear the band.
  c.low_part_sigmas = 0.0;
  const SegmentationResult without = segment(P, c);
  std::size_t kept = 0;
  for (const auto& o : without.objects) kept += o.indices.size();
  EXPECT_LT(static_cast<double>(kept), 0.35 * static_cast<double>(P.rows() - n_table));
  c.low_part_sigmas = -1.0;
  EXPECT_THROW(segment(P, c), std::invalid_argument);
}
