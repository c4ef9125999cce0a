#include <gtest/gtest.h>
#include <graspxfer/core/depth.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

using namespace graspxfer;

namespace {

Eigen::Matrix3d camera(double fx = 500.0, double fy = 520.0, double cx = 3.5, double cy = 2.5) {
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

}  // namespace

TEST(Depth, BackProjectsEveryPixelThroughK) {
  io::DepthImage d(6, 8);  // 6 rows (height), 8 columns (width)
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 8; ++u) d(v, u) = 1000.0 + 10.0 * v + u;  // millimetres
  const Eigen::Matrix3d K = camera();
  const io::CloudData c = io::cloud_from_depth(d, K, 0.001);
  ASSERT_EQ(c.points.rows(), 48);
  EXPECT_EQ(c.width, 8);
  EXPECT_EQ(c.height, 6);
  EXPECT_TRUE(c.organized());
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 8; ++u) {
      const Eigen::Vector3d p = c.points.row(v * 8 + u).transpose();
      EXPECT_NEAR(p.z(), d(v, u) * 0.001, 1e-12);
      // Projecting the point back lands on its pixel.
      const Eigen::Vector3d uv = K * p / p.z();
      EXPECT_NEAR(uv.x(), u, 1e-9);
      EXPECT_NEAR(uv.y(), v, 1e-9);
      EXPECT_EQ(c.indices[static_cast<std::size_t>(v * 8 + u)], v * 8 + u);
    }
  // Pixel (0, 0) is left of and above the principal point: x < 0, y < 0.
  EXPECT_NEAR(c.points(0, 0), (0 - 3.5) / 500.0 * 1.0, 1e-12);
  EXPECT_NEAR(c.points(0, 1), (0 - 2.5) / 520.0 * 1.0, 1e-12);
}

TEST(Depth, SkewIsInverted) {
  io::DepthImage d = io::DepthImage::Constant(3, 4, 2.0);
  Eigen::Matrix3d K = camera();
  K(0, 1) = 7.0;
  const io::CloudData c = io::cloud_from_depth(d, K);
  for (int i = 0; i < 12; ++i) {
    const Eigen::Vector3d uv = K * c.points.row(i).transpose() / 2.0;
    EXPECT_NEAR(uv.x(), i % 4, 1e-9);
    EXPECT_NEAR(uv.y(), i / 4, 1e-9);
  }
}

TEST(Depth, InvalidPixelsBecomeNaNRows) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  io::DepthImage d(1, 6);
  d << 0.0, -1.0, nan, inf, 0.5, -inf;
  const io::CloudData c = io::cloud_from_depth(d, camera());
  ASSERT_EQ(c.points.rows(), 6);
  for (int i : {0, 1, 2, 3, 5}) EXPECT_TRUE(c.points.row(i).array().isNaN().all()) << i;
  EXPECT_TRUE(c.points.row(4).allFinite());
  EXPECT_DOUBLE_EQ(c.points(4, 2), 0.5);
}

TEST(Depth, ColoursFollowThePixels) {
  io::DepthImage d = io::DepthImage::Constant(2, 3, 1.0);
  io::Colors rgb(6, 3);
  for (int i = 0; i < 6; ++i) rgb.row(i) << static_cast<std::uint8_t>(i), 10, 20;
  const io::CloudData c = io::cloud_from_depth(d, camera(), 1.0, &rgb);
  ASSERT_EQ(c.colors.rows(), 6);
  EXPECT_EQ(c.colors(4, 0), 4);
  io::Colors wrong(5, 3);
  EXPECT_THROW(io::cloud_from_depth(d, camera(), 1.0, &wrong), std::invalid_argument);
}

TEST(Depth, RejectsBadArguments) {
  const io::DepthImage d = io::DepthImage::Constant(2, 2, 1.0);
  EXPECT_THROW(io::cloud_from_depth(io::DepthImage(0, 4), camera()), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(0.0)), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(-500.0)), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(500.0, 0.0)), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(std::numeric_limits<double>::quiet_NaN())), std::invalid_argument);
  Eigen::Matrix3d K = camera();
  K(2, 2) = 0.0;
  EXPECT_THROW(io::cloud_from_depth(d, K), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(), -0.001), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(), 0.0), std::invalid_argument);
  EXPECT_THROW(io::cloud_from_depth(d, camera(), std::numeric_limits<double>::infinity()), std::invalid_argument);
  try {
    io::cloud_from_depth(d, camera(0.0));
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fx"), std::string::npos) << e.what();
  }
}

namespace {
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = testing::TempDir() + "graspxfer_depth_" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return path;
}
}  // namespace

TEST(Intrinsics, ReadsFxFyCxCyAndMatrices) {
  const io::Intrinsics a = io::read_intrinsics(write_temp(
      "a.json",
      R"({"fx": 600.5, "fy": 601, "cx": 320, "cy": 240, "width": 640, "height": 480, "depth_scale": 0.001})"));
  EXPECT_DOUBLE_EQ(a.K(0, 0), 600.5);
  EXPECT_DOUBLE_EQ(a.K(1, 1), 601.0);
  EXPECT_DOUBLE_EQ(a.K(0, 2), 320.0);
  EXPECT_DOUBLE_EQ(a.K(1, 2), 240.0);
  EXPECT_DOUBLE_EQ(a.K(2, 2), 1.0);
  EXPECT_EQ(a.width, 640);
  EXPECT_EQ(a.height, 480);
  EXPECT_DOUBLE_EQ(a.depth_scale, 0.001);
  const io::Intrinsics b = io::read_intrinsics(write_temp(
      "b.yaml", "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [500, 0, 10, 0, 510, 20, 0, 0, 1]\nimage_width: 64\n"));
  EXPECT_DOUBLE_EQ(b.K(1, 1), 510.0);
  EXPECT_DOUBLE_EQ(b.K(0, 2), 10.0);
  EXPECT_EQ(b.width, 64);
  EXPECT_EQ(b.height, 0);
  const io::Intrinsics c =
      io::read_intrinsics(write_temp("c.yml", "intrinsics:\n  K: [[400, 0, 1], [0, 401, 2], [0, 0, 1]]\n"));
  EXPECT_DOUBLE_EQ(c.K(1, 1), 401.0);
}

TEST(Intrinsics, BadFilesRaiseIOErrorNamingTheKey) {
  auto message = [](const std::string& text, const std::string& name) {
    try {
      io::read_intrinsics(write_temp(name, text));
    } catch (const IOError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"fx": 0, "fy": 1, "cx": 0, "cy": 0})", "z.json").find("fx"), std::string::npos);
  EXPECT_NE(message(R"({"fx": 1, "fy": 1, "cx": 0})", "m.json").find("cy"), std::string::npos);
  EXPECT_NE(message(R"({"K": [1, 2, 3]})", "k.json").find("K"), std::string::npos);
  EXPECT_NE(message(R"({"fx": "a", "fy": 1, "cx": 0, "cy": 0})", "s.json").find("fx"), std::string::npos);
  EXPECT_NE(message(R"([1, 2])", "l.json").find("mapping"), std::string::npos);
  EXPECT_NE(message("{", "t.json").find("JSON"), std::string::npos);
  EXPECT_THROW(io::read_intrinsics(testing::TempDir() + "graspxfer_depth_missing.json"), IOError);
}
