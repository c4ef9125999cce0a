// The perception steps one by one: DBSCAN, LCCP, voxel grid, crop, background, plane, outliers,
// normals, oriented box.
#include "perception_scenes.hpp"

#include <gtest/gtest.h>

using namespace graspxfer;
using namespace graspxfer::perception;
using namespace perception_scenes;

// ------------------------------------------------------------------ DBSCAN

TEST(Dbscan, CoreBorderAndNoiseAsInEster1996) {
  // Two 3 x 3 grids (A at x 0..0.02, B at x 0.04..0.06) and a point b = (0.03, 0.01) between the
  // middles of their facing edges; eps = 0.0105 reaches the 4-neighbours only.
  std::vector<Eigen::Vector3d> pts;
  grid3(pts, 0.0, 0.0);               // rows 0..8 (row 3 * i + j is (0.01 i, 0.01 j))
  grid3(pts, 0.04, 0.0);              // rows 9..17
  pts.emplace_back(0.03, 0.01, 0.0);  // 18: b
  pts.emplace_back(1.0, 1.0, 0.0);    // 19: isolated
  pts.emplace_back(2.0, 2.0, 0.0);    // 20, 21: a pair, neither core
  pts.emplace_back(2.01, 2.0, 0.0);
  const Cloud P = rows_of(pts);
  const DbscanResult r = dbscan(P, 0.0105, 4);
  ASSERT_EQ(r.num_clusters, 2);
  // Grid corners have 3 points in reach (themselves included): border; edges and centres are core.
  for (int g = 0; g < 2; ++g)
    for (int k = 0; k < 9; ++k) {
      const int i = 9 * g + k;
      EXPECT_EQ(r.labels[static_cast<std::size_t>(i)], g) << i;
      const bool corner = k == 0 || k == 2 || k == 6 || k == 8;
      EXPECT_EQ(r.core[static_cast<std::size_t>(i)], corner ? 0 : 1) << i;
    }
  // b reaches one core of each grid but has only 3 points in reach: a border point of the first
  // cluster found. It does not join the clusters (Euclidean clustering would make one cluster).
  EXPECT_EQ(r.labels[18], 0);
  EXPECT_EQ(r.core[18], 0);
  EXPECT_EQ(r.labels[19], -1);
  EXPECT_EQ(r.labels[20], -1);
  EXPECT_EQ(r.labels[21], -1);

  // In the reverse order B is found first and b becomes its border point.
  Cloud Q = P;
  for (int k = 0; k < 9; ++k) Q.row(k).swap(Q.row(9 + k));
  const DbscanResult q = dbscan(Q, 0.0105, 4);
  ASSERT_EQ(q.num_clusters, 2);
  EXPECT_EQ(q.labels[0], 0);   // B's points, now first
  EXPECT_EQ(q.labels[9], 1);   // A's
  EXPECT_EQ(q.labels[18], 0);  // b goes with B

  // min_points 1: every point is core; the pair is one cluster, b links A and B.
  const DbscanResult all = dbscan(P, 0.0105, 1);
  EXPECT_EQ(all.num_clusters, 3);
  EXPECT_EQ(all.labels[20], all.labels[21]);
  EXPECT_EQ(all.labels[0], all.labels[17]);
  EXPECT_EQ(std::count(all.core.begin(), all.core.end(), 1), 22);
}

TEST(Dbscan, DensityNotJustDistance) {
  // A chain of points 8 mm apart: every point is within eps = 1 cm of the next, so single-linkage
  // (Euclidean cluster extraction) makes one cluster; with min_points 4 no point is core.
  std::vector<Eigen::Vector3d> chain;
  for (int k = 0; k < 30; ++k) chain.emplace_back(0.008 * k, 0.0, 0.0);
  const DbscanResult r = dbscan(rows_of(chain), 0.01, 4);
  EXPECT_EQ(r.num_clusters, 0);
  EXPECT_TRUE(std::all_of(r.labels.begin(), r.labels.end(), [](int l) { return l == -1; }));
  const DbscanResult s = dbscan(rows_of(chain), 0.01, 3);
  EXPECT_EQ(s.num_clusters, 1);
  EXPECT_EQ(s.core[0], 0);  // the ends have two points in reach: border
  EXPECT_EQ(s.core[1], 1);
  EXPECT_EQ(s.labels[0], 0);
  EXPECT_EQ(dbscan(Cloud(0, 3), 0.01, 3).num_clusters, 0);
  EXPECT_THROW(dbscan(rows_of(chain), 0.0, 3), std::invalid_argument);
  EXPECT_THROW(dbscan(rows_of(chain), 0.01, 0), std::invalid_argument);
}

TEST(Dbscan, CreasesCutTouchingSurfacesButNotConvexEdgesOrSmoothBowls) {
  const Eigen::Vector3d sensor(0.3, 0.3, 1.0);
  // Concave: a floor and a wall meeting at x = 0 (like two objects touching), seen from the sensor.
  const std::vector<Eigen::Vector3d> concave = floor_and_wall();
  const Cloud C = rows_of(concave);
  const Cloud Cn = estimate_normals(C, 0.01, sensor);
  EXPECT_EQ(dbscan(C, 0.01, 6).num_clusters, 1);
  const DbscanResult cut = dbscan(C, 0.01, 6, &Cn, 0.35, 0.3);
  ASSERT_EQ(cut.num_clusters, 2);
  // Points away from the crease keep their surface's cluster.
  const int floor_label = cut.labels[concave.size() / 2], wall_label = cut.labels.back();
  EXPECT_GE(floor_label, 0);
  EXPECT_GE(wall_label, 0);
  EXPECT_NE(floor_label, wall_label);
  for (Eigen::Index i = 0; i < C.rows(); ++i) {
    const int l = cut.labels[static_cast<std::size_t>(i)];
    if (C(i, 0) > 0.02) {
      EXPECT_EQ(l, floor_label) << i;
    } else if (C(i, 2) > 0.02) {
      EXPECT_EQ(l, wall_label) << i;
    }
  }

  // Convex: the top and side faces of a box seen from above stay one cluster.
  std::vector<Eigen::Vector3d> convex;
  box(convex, {0.0, 0.0, 0.0}, {0.1, 0.1, 0.1}, 0.005);
  const Cloud V = rows_of(convex);
  const Cloud Vn = -estimate_normals(V, 0.01, Eigen::Vector3d(0.05, 0.05, 0.05));  // outward normals
  const DbscanResult whole = dbscan(V, 0.01, 6, &Vn, 0.35, 0.3);
  EXPECT_EQ(whole.num_clusters, 1);

  // Smoothly concave: the inside of a half cylinder of radius 5 cm seen from its axis.
  std::vector<Eigen::Vector3d> bowl;
  for (double a = 0.0; a <= M_PI + 1e-9; a += 0.1)
    for (double y = 0.0; y <= 0.1 + 1e-9; y += 0.005) bowl.emplace_back(0.05 * std::cos(a), y, -0.05 * std::sin(a));
  const Cloud B = rows_of(bowl);
  const Cloud Bn = estimate_normals(B, 0.01, Eigen::Vector3d(0.0, 0.05, 0.0));
  EXPECT_EQ(dbscan(B, 0.01, 6, &Bn, 0.35, 0.3).num_clusters, 1);
  const Cloud wrong(3, 3);
  EXPECT_THROW(dbscan(B, 0.01, 6, &wrong, 0.35), std::invalid_argument);
}

TEST(Lccp, ConcaveSeamsSeparateConvexEdgesJoinAndTheResultIsAFunctionOfTheInput) {
  SegmentationConfig cfg;
  cfg.viewpoint = Eigen::Vector3d(0.3, 0.3, 1.0);
  // A floor and a wall meeting concavely at x = 0 (two objects touching): two segments.
  const std::vector<Eigen::Vector3d> concave = floor_and_wall();
  const Cloud C = rows_of(concave);
  const LccpResult cut = lccp(C, 0.005, cfg);
  ASSERT_EQ(cut.num_segments, 2);
  EXPECT_GT(cut.supervoxels, 10);
  const int floor_label = cut.labels[concave.size() / 2], wall_label = cut.labels.back();
  EXPECT_NE(floor_label, wall_label);
  int wrong = 0;
  for (Eigen::Index i = 0; i < C.rows(); ++i) {
    const int l = cut.labels[static_cast<std::size_t>(i)];
    if (C(i, 0) > 0.03 && l != floor_label) ++wrong;
    if (C(i, 2) > 0.03 && l != wall_label) ++wrong;
  }
  EXPECT_EQ(wrong, 0);
  // Same input, same labels.
  for (int k = 0; k < 3; ++k) EXPECT_EQ(lccp(C, 0.005, cfg).labels, cut.labels);

  // The faces of a box seen from outside meet convexly: one segment.
  std::vector<Eigen::Vector3d> convex;
  box(convex, {0.0, 0.0, 0.0}, {0.1, 0.1, 0.1}, 0.005);
  std::vector<Eigen::Vector3d> top_and_sides;  // what a sensor above one corner sees
  for (const auto& p : convex)
    if (p.z() > 0.1 - 1e-9 || p.x() > 0.1 - 1e-9 || p.y() > 0.1 - 1e-9) top_and_sides.push_back(p);
  SegmentationConfig above = cfg;
  above.viewpoint = Eigen::Vector3d(0.4, 0.4, 0.5);
  EXPECT_EQ(lccp(rows_of(top_and_sides), 0.005, above).num_segments, 1);

  // Bad arguments name themselves.
  EXPECT_THROW(lccp(C, 0.0, cfg), std::invalid_argument);
  SegmentationConfig small_seed = cfg;
  small_seed.supervoxel_seed = 0.004;
  EXPECT_THROW(lccp(C, 0.005, small_seed), std::invalid_argument);
  const Colors few(3, 3);
  EXPECT_THROW(lccp(C, 0.005, cfg, &few), std::invalid_argument);
  // Tiny and empty inputs are one segment or none, not a crash.
  EXPECT_EQ(lccp(Cloud(0, 3), 0.005, cfg).num_segments, 0);
  EXPECT_EQ(lccp(C.topRows(2), 0.005, cfg).num_segments, 1);
}

TEST(Lccp, TheInsideOfACupJoinsItsOutside) {
  // A half cylinder seen from its axis side (concave, "inside") next to a flat convex-facing patch
  // 2 cm away: merge_containers joins them; a convex piece alone is never a container.
  SegmentationConfig cfg;
  cfg.viewpoint = Eigen::Vector3d(0.0, 0.05, 0.3);
  std::vector<Eigen::Vector3d> pts;
  for (double a = 0.0; a <= M_PI + 1e-9; a += 0.08)
    for (double y = 0.0; y <= 0.1 + 1e-9; y += 0.005) pts.emplace_back(0.05 * std::cos(a), y, -0.05 * std::sin(a));
  const auto n_inside = static_cast<int>(pts.size());
  patch(pts, 0.07, 0.15, 0.0, 0.1, 0.0, 0.005);
  const Cloud P = rows_of(pts);
  std::vector<int> labels(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) labels[i] = static_cast<int>(i) < n_inside ? 0 : 1;
  std::vector<int> joined = labels;
  EXPECT_EQ(merge_containers(P, joined, cfg), 1);
  // Farther than container_distance: they stay apart.
  SegmentationConfig near = cfg;
  near.container_distance = 0.015;
  std::vector<int> apart = labels;
  EXPECT_EQ(merge_containers(P, apart, near), 2);
  // Seen from the other side the half cylinder is convex: no container, no join.
  SegmentationConfig below = cfg;
  below.viewpoint = Eigen::Vector3d(0.0, 0.05, -0.3);
  std::vector<int> convex = labels;
  EXPECT_EQ(merge_containers(P, convex, below), 2);
  // Across the view (parallel to the table, perpendicular to the line of sight, here -z) the
  // inside must lie within what it joins. With the table's normal along y, "across" is x, where the
  // patch lies beside the inside, not around it: a neighbour, not the cup's outside.
  std::vector<int> beside = labels;
  EXPECT_EQ(merge_containers(P, beside, cfg, Eigen::Vector3d(0.0, 1.0, 0.0)), 2);
  // With the table's normal along x, "across" is y, where the patch spans the inside's 0.1 m.
  std::vector<int> around = labels;
  EXPECT_EQ(merge_containers(P, around, cfg, Eigen::Vector3d(1.0, 0.0, 0.0)), 1);
  // With colours: one colour in two shades joins; two colours stay apart (seam_color_distance),
  // unless the gate is off or they are too dark to tell (mean channel below 50).
  Colors shades(P.rows(), 3), two(P.rows(), 3), dark(P.rows(), 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const bool inside = i < n_inside;
    shades.row(i) << (inside ? 200 : 150), (inside ? 40 : 30), (inside ? 40 : 30);
    two.row(i) << (inside ? 200 : 30), 40, (inside ? 40 : 200);
    dark.row(i) << (inside ? 60 : 5), 10, (inside ? 5 : 60);
  }
  std::vector<int> dim = labels;
  EXPECT_EQ(merge_containers(P, dim, cfg, Eigen::Vector3d::Zero(), &dark), 1);
  EXPECT_DOUBLE_EQ(cfg.seam_color_distance, 0.08);
  std::vector<int> shaded = labels, coloured = labels, gate_off = labels;
  EXPECT_EQ(merge_containers(P, shaded, cfg, Eigen::Vector3d::Zero(), &shades), 1);
  EXPECT_EQ(merge_containers(P, coloured, cfg, Eigen::Vector3d::Zero(), &two), 2);
  SegmentationConfig off = cfg;
  off.seam_color_distance = 0.0;
  EXPECT_EQ(merge_containers(P, gate_off, off, Eigen::Vector3d::Zero(), &two), 1);
  const Colors few(3, 3);
  std::vector<int> bad_colors = labels;
  EXPECT_THROW(merge_containers(P, bad_colors, cfg, Eigen::Vector3d::Zero(), &few), std::invalid_argument);
  std::vector<int> short_labels(3, 0);
  EXPECT_THROW(merge_containers(P, short_labels, cfg), std::invalid_argument);
  std::vector<int> nan_up = labels;
  EXPECT_THROW(merge_containers(P, nan_up, cfg, Eigen::Vector3d(NAN, 0.0, 0.0)), std::invalid_argument);
}

TEST(Lccp, ASegmentOfTwoColoursSplitsWhereItsColourBoundaryIsACrease) {
  // A floor and a wall meeting in a concave crease, in one segment: red floor and blue wall are two
  // objects (split_colours parts them); the same two colours printed on one flat patch, or one
  // colour over the crease, stay one segment.
  SegmentationConfig cfg;
  cfg.viewpoint = Eigen::Vector3d(0.3, 0.0, 0.4);
  const std::vector<Eigen::Vector3d> fw = floor_and_wall();
  const Cloud P = rows_of(fw);
  Colors two(P.rows(), 3), one(P.rows(), 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const bool wall = P(i, 0) < 1e-9 && P(i, 2) > 1e-9;
    two.row(i) << (wall ? 30 : 200), 40, (wall ? 200 : 40);
    one.row(i) << 200, 40, 40;
  }
  std::vector<int> labels(static_cast<std::size_t>(P.rows()), 0);
  std::vector<int> split = labels, uniform = labels, no_colours = labels;
  EXPECT_EQ(split_colours(P, split, cfg, &two), 2);
  for (Eigen::Index i = 0; i < P.rows(); ++i)  // the parts are the floor and the wall
    EXPECT_EQ(split[static_cast<std::size_t>(i)], split[0] == 0 ? two(i, 0) < 100 : two(i, 0) >= 100);
  EXPECT_EQ(split_colours(P, uniform, cfg, &one), 1);
  EXPECT_EQ(split_colours(P, no_colours, cfg, nullptr), 1);
  // One flat patch, its left half red and its right half blue: a print, not two objects.
  std::vector<Eigen::Vector3d> flat;
  patch(flat, 0.0, 0.2, -0.1, 0.1, 0.0, 0.005);
  const Cloud F = rows_of(flat);
  Colors printed(F.rows(), 3);
  for (Eigen::Index i = 0; i < F.rows(); ++i)
    printed.row(i) << (F(i, 0) < 0.1 ? 200 : 30), 40, (F(i, 0) < 0.1 ? 40 : 200);
  std::vector<int> print(static_cast<std::size_t>(F.rows()), 0);
  EXPECT_EQ(split_colours(F, print, cfg, &printed), 1);
  EXPECT_FALSE(cfg.split_colours);  // off by default (benchmarks/README.md)
  const Colors few(3, 3);
  std::vector<int> bad = labels;
  EXPECT_THROW(split_colours(P, bad, cfg, &few), std::invalid_argument);
  std::vector<int> short_labels(3, 0);
  EXPECT_THROW(split_colours(P, short_labels, cfg, &two), std::invalid_argument);
  SegmentationConfig negative = cfg;
  negative.color_uniformity = -1.0;
  EXPECT_THROW(check_config(negative), std::invalid_argument);
}

TEST(Lccp, PiecesAnOccluderSplitsJoin) {
  // A red bar on a table 0.8 m below the camera (at the origin, looking along +z), its middle hidden
  // by a blue box 10 cm nearer the camera: the camera sees two red pieces 4 cm apart
  // (join_occluded joins them). The same pieces with nothing in front, the table seen between them,
  // are two objects; so are pieces of two colours, pieces without colours, and pieces farther apart
  // than occluded_gap.
  SegmentationConfig cfg;
  const double h = 0.005, z_table = 0.8, z_bar = 0.78, z_box = 0.68;
  const auto hidden = [&](double x, double y, double z) {  // behind the box, seen from the origin
    return std::abs(x * z_box / z) <= 0.015 && std::abs(y * z_box / z) <= 0.04;
  };
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> labels;
  for (double x = -0.12; x <= 0.12 + 1e-9; x += h)
    for (double y = -0.01; y <= 0.01 + 1e-9; y += h)
      if (!hidden(x, y, z_bar)) {
        pts.emplace_back(x, y, z_bar);
        labels.push_back(x < 0 ? 0 : 1);
      }
  const auto n_bar = static_cast<Eigen::Index>(pts.size());
  for (double x = -0.015; x <= 0.015 + 1e-9; x += h)
    for (double y = -0.04; y <= 0.04 + 1e-9; y += h) {
      pts.emplace_back(x, y, z_box);
      labels.push_back(2);
    }
  const Cloud P = rows_of(pts);
  std::vector<Eigen::Vector3d> table, open_table;
  for (double x = -0.2; x <= 0.2 + 1e-9; x += h)
    for (double y = -0.15; y <= 0.15 + 1e-9; y += h) {
      const bool under_bar = std::abs(x) <= 0.12 && std::abs(y) <= 0.01;
      if (!under_bar) open_table.emplace_back(x, y, z_table);
      if (!under_bar && !hidden(x, y, z_table)) table.emplace_back(x, y, z_table);
    }
  Cloud scene(P.rows() + static_cast<Eigen::Index>(table.size()), 3);
  scene << P, rows_of(table);
  Colors colours(P.rows(), 3), two(P.rows(), 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const bool bar = i < n_bar;
    colours.row(i) << (bar ? 200 : 30), 40, (bar ? 40 : 200);
    two.row(i) << (bar ? 200 : 30), (bar && labels[static_cast<std::size_t>(i)] == 1 ? 200 : 40), (bar ? 40 : 200);
  }
  std::vector<int> joined = labels;
  EXPECT_EQ(join_occluded(P, joined, scene, cfg, &colours), 2);
  EXPECT_EQ(joined.front(), joined[static_cast<std::size_t>(n_bar - 1)]);  // the left and right pieces
  EXPECT_NE(joined.front(), joined.back());                                // and the box apart
  // The bar's pieces alone, the table seen between them: apart.
  const Cloud bar = P.topRows(n_bar);
  Cloud seen(n_bar + static_cast<Eigen::Index>(open_table.size()), 3);
  seen << bar, rows_of(open_table);
  std::vector<int> bar_labels(labels.begin(), labels.begin() + n_bar);
  const Colors bar_colours = colours.topRows(n_bar);
  EXPECT_EQ(join_occluded(bar, bar_labels, seen, cfg, &bar_colours), 2);
  std::vector<int> two_colours = labels, no_colours = labels, far_apart = labels;
  EXPECT_EQ(join_occluded(P, two_colours, scene, cfg, &two), 3);
  EXPECT_EQ(join_occluded(P, no_colours, scene, cfg, nullptr), 3);
  SegmentationConfig near = cfg;
  near.occluded_gap = 0.03;
  EXPECT_EQ(join_occluded(P, far_apart, scene, near, &colours), 3);
  // segment() joins them by default, with the table in the scene.
  Colors scene_colours(scene.rows(), 3);
  scene_colours.topRows(P.rows()) = colours;
  for (Eigen::Index i = P.rows(); i < scene.rows(); ++i) scene_colours.row(i) << 120, 120, 120;
  const SegmentationResult with = segment(scene, cfg, nullptr, &scene_colours);
  SegmentationConfig off = cfg;
  off.join_occluded = false;
  const SegmentationResult without = segment(scene, off, nullptr, &scene_colours);
  ASSERT_EQ(with.status, SegmentationStatus::Ok);
  EXPECT_EQ(with.objects.size(), 2u);
  EXPECT_EQ(without.objects.size(), 3u);
  // Bad input is refused with the name of what is wrong.
  std::vector<int> short_labels(3, 0);
  EXPECT_THROW(join_occluded(P, short_labels, scene, cfg, &colours), std::invalid_argument);
  const Colors few(3, 3);
  std::vector<int> bad_colours = labels;
  EXPECT_THROW(join_occluded(P, bad_colours, scene, cfg, &few), std::invalid_argument);
  SegmentationConfig negative = cfg;
  negative.occluded_gap = -0.01;
  EXPECT_THROW(check_config(negative), std::invalid_argument);
}

// ------------------------------------------------------------------ single steps

TEST(VoxelGrid, CentroidsCountsAndMapping) {
  Cloud p(7, 3);
  p << 0.001, 0.001, 0.001,    //
      0.003, 0.004, 0.002,     // same 5 mm voxel as row 0
      0.011, 0.001, 0.001,     //
      kNaN, 0.0, 0.0,          //
      0.012, 0.003, 0.004,     // same voxel as row 2
      -0.5, 0.2, 0.1,          //
      0.0014, 0.0012, 0.0044;  // voxel of row 0
  const VoxelGridResult v = voxel_grid(p, 0.005);
  ASSERT_EQ(v.points.rows(), 3);
  EXPECT_EQ(v.voxel_of, (std::vector<int>{0, 0, 1, -1, 1, 2, 0}));
  EXPECT_EQ(v.counts, (std::vector<int>{3, 2, 1}));
  EXPECT_LT((v.points.row(0) - (p.row(0) + p.row(1) + p.row(6)) / 3.0).norm(), 1e-15);
  EXPECT_LT((v.points.row(1) - (p.row(2) + p.row(4)) / 2.0).norm(), 1e-15);
  EXPECT_EQ(v.points.row(2), p.row(5));
  const VoxelGridResult id = voxel_grid(p, 0.0);
  EXPECT_EQ(id.points.rows(), 6);
  EXPECT_EQ(id.voxel_of, (std::vector<int>{0, 1, 2, -1, 3, 4, 5}));
  EXPECT_THROW(voxel_grid(p, -1.0), std::invalid_argument);
  EXPECT_THROW(voxel_grid(Cloud::Constant(2, 3, 1.0) + Cloud::Identity(2, 3) * 100.0, 1e-6), std::invalid_argument);
}

TEST(CropBox, CameraAndBaseFrames) {
  Cloud p(5, 3);
  p << 0.0, 0.0, 1.0,    //
      0.2, 0.0, 1.0,     //
      0.0, 0.0, 1.3,     //
      kNaN, kNaN, kNaN,  //
      0.05, -0.05, 0.9;
  OrientedBox box;
  box.center = Eigen::Vector3d(0.0, 0.0, 1.0);
  box.extents = Eigen::Vector3d(0.2, 0.2, 0.3);
  EXPECT_EQ(crop_box(p, box), (std::vector<int>{0, 4}));
  EXPECT_TRUE(box.contains(Eigen::Vector3d(0.1, 0.1, 1.15)));
  EXPECT_FALSE(box.contains(Eigen::Vector3d(0.1, 0.1, 1.16)));

  // The same workspace given in a robot base frame, with the camera 1 m above the base looking down.
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  T_base_camera.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T_base_camera.translation() = Eigen::Vector3d(0.5, 0.0, 1.0);
  OrientedBox in_base;
  in_base.center = T_base_camera * box.center;  // (0.5, 0, 0)
  in_base.rotation = Eigen::AngleAxisd(0.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  in_base.extents = box.extents;
  EXPECT_EQ(crop_box(p, in_base, T_base_camera), (std::vector<int>{0, 4}));

  SegmentationConfig c;
  c.crop = true;
  c.roi = in_base;
  c.roi_frame = Frame::Base;
  c.T_base_camera = T_base_camera;
  c.max_planes = 0;
  c.outlier_neighbours = 0;
  c.min_cluster_points = 1;
  c.cluster_min_points = 1;
  const SegmentationResult r = segment(p, c);
  ASSERT_EQ(r.steps.size(), 6u);
  EXPECT_EQ(r.steps[1].name, "crop");
  EXPECT_EQ(r.steps[1].points, 2);

  OrientedBox bad = box;
  bad.rotation(0, 0) = 2.0;
  EXPECT_THROW(crop_box(p, bad), std::invalid_argument);
}

TEST(RemoveBackground, DropsThePointsOfTheSnapshotOnly) {
  const Synthetic empty = tabletop(false, 3), scene = tabletop(true, 4);
  // The snapshot holds the same points in the air as the scene: only the objects remain.
  std::vector<int> expected;
  for (std::size_t i = 0; i < scene.label.size(); ++i)
    if (scene.label[i] >= 0) expected.push_back(static_cast<int>(i));
  // Objects float 3 cm above the table: every object point is farther than 1 cm from the snapshot.
  EXPECT_EQ(remove_background(scene.points, empty.points, 0.01), expected);
  // Against itself nothing remains; an empty snapshot keeps every finite point.
  EXPECT_TRUE(remove_background(scene.points, scene.points, 0.001).empty());
  EXPECT_EQ(remove_background(scene.points, Cloud(0, 3), 0.01).size(),
            static_cast<std::size_t>(finite_rows(scene.points)));
  EXPECT_THROW(remove_background(scene.points, empty.points, 0.0), std::invalid_argument);
}

TEST(RemovePlane, FindsATiltedNoisyPlaneAndItsNoiseBand) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.001);
  const Eigen::Vector3d n = Eigen::Vector3d(0.1, -0.6, -0.8).normalized();  // towards the sensor at the origin
  const double d = 0.7;                                                     // n.p + d = 0
  const Eigen::Vector3d u = n.unitOrthogonal(), w = n.cross(u);
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> kind;  // 0 plane, 1 above, 2 below
  for (int i = -40; i <= 40; ++i)
    for (int j = -40; j <= 40; ++j) {
      pts.push_back(-d * n + 0.005 * i * u + 0.005 * j * w + noise(rng) * n);
      kind.push_back(0);
    }
  for (int k = 0; k < 200; ++k) {
    pts.push_back(-d * n + 0.001 * k * u + (0.02 + 0.0005 * k) * n);
    kind.push_back(1);
    pts.push_back(-d * n + 0.001 * k * w - (0.03 + 0.0005 * k) * n);
    kind.push_back(2);
  }
  pts.emplace_back(kNaN, 0.0, 0.0);
  kind.push_back(3);
  const Cloud P = rows_of(pts);
  const PlaneResult r = remove_plane(P);
  ASSERT_TRUE(r.found);
  EXPECT_LT((r.coefficients.head<3>() - n).norm(), 2e-3);
  EXPECT_NEAR(r.coefficients[3], d, 1e-3);
  EXPECT_NEAR(r.sigma, 0.001, 2e-4);
  EXPECT_NEAR(r.band, 4.0 * r.sigma, 1e-12);
  EXPECT_EQ(r.kept, rows_with(kind, 1));
  EXPECT_GE(r.inliers.size(), 6561u * 99 / 100);
  // Keeping what lies behind the plane, and a fixed band.
  const PlaneResult keep = remove_plane(P, 0.01, 0.0, 1000, 0.1, false);
  EXPECT_EQ(keep.band, 0.01);
  std::vector<int> both = rows_with(kind, 1), below = rows_with(kind, 2);
  both.insert(both.end(), below.begin(), below.end());
  std::sort(both.begin(), both.end());
  EXPECT_EQ(keep.kept, both);
  // A plane normal required along x is not there; a sphere has no plane.
  EXPECT_FALSE(
      remove_plane(P, 0.01, 4.0, 1000, 0.1, true, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 0.1).found);
  std::vector<Eigen::Vector3d> ball;
  sphere(ball, {0.0, 0.0, 1.0}, 0.2, 2000);  // a 2 cm band through its centre holds 5% of it
  const PlaneResult none = remove_plane(rows_of(ball));
  EXPECT_FALSE(none.found);
  EXPECT_EQ(none.kept.size(), 2000u);
}

TEST(RemoveOutliers, DropsIsolatedPoints) {
  std::vector<Eigen::Vector3d> pts;
  patch(pts, 0.0, 0.1, 0.0, 0.1, 0.0, 0.005);
  const int n = static_cast<int>(pts.size());
  pts.emplace_back(0.05, 0.05, 0.2);
  pts.emplace_back(0.5, 0.5, 0.5);
  pts.emplace_back(kNaN, kNaN, kNaN);
  EXPECT_EQ(remove_outliers(rows_of(pts), 10, 2.0), range(0, n));
  EXPECT_THROW(remove_outliers(rows_of(pts), 0, 2.0), std::invalid_argument);
}

TEST(Normals, RadialOnASphereAndTowardsTheSensor) {
  std::vector<Eigen::Vector3d> pts;
  const Eigen::Vector3d c(0.0, 0.0, 1.0);
  sphere(pts, c, 0.05, 4000);
  const Cloud P = rows_of(pts);
  const Cloud N = estimate_normals(P, 0.01, Eigen::Vector3d::Zero());
  double worst = 0.0;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    Eigen::Vector3d radial = (P.row(i).transpose() - c).normalized();
    const Eigen::Vector3d sight = -P.row(i).transpose().normalized();
    EXPECT_NEAR(N.row(i).norm(), 1.0, 1e-9);
    if (std::abs(radial.dot(sight)) < 0.1) continue;  // near the silhouette either flip is fair
    if (radial.dot(sight) < 0) radial = -radial;      // towards the sensor at the origin
    worst = std::max(worst, (N.row(i).transpose() - radial).norm());
  }
  EXPECT_LT(worst, 0.02);
  // A lone pair of points still gets a unit normal (towards the sensor).
  Cloud two(2, 3);
  two << 0.0, 0.0, 1.0, 0.5, 0.0, 1.0;
  const Cloud M = estimate_normals(two, 0.01);
  EXPECT_NEAR(M(0, 2), -1.0, 1e-12);
}

TEST(OrientedBox, RecoversABoxPose) {
  std::vector<Eigen::Vector3d> pts;
  box(pts, {-0.1, -0.04, -0.02}, {0.1, 0.04, 0.02}, 0.004);
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const Eigen::Vector3d t(0.2, -0.1, 0.9);
  Cloud P = rows_of(pts);
  P = ((P * R.transpose()).rowwise() + t.transpose()).eval();
  const OrientedBox b = oriented_bounding_box(P);
  EXPECT_LT((b.extents - Eigen::Vector3d(0.2, 0.08, 0.04)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((b.center - t).norm(), 1e-9);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(std::abs(b.rotation.col(k).dot(R.col(k))), 1.0, 1e-9);
  EXPECT_NEAR(b.rotation.determinant(), 1.0, 1e-12);
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    ASSERT_TRUE(b.contains(P.row(i).transpose() + (b.center - P.row(i).transpose()) * 1e-9));
}

// ------------------------------------------------------------------ the chain
