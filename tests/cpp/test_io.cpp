#include <gtest/gtest.h>
#include <graspxfer/core/io.hpp>

#include <sys/stat.h>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

using namespace graspxfer;

namespace {

std::string temp(const std::string& name) { return testing::TempDir() + "graspxfer_io_" + name; }

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

// Expects an IOError whose message names the file and contains `what`.
void expect_io_error(const std::string& path, const std::string& what, bool mesh = false) {
  try {
    if (mesh)
      io::read_mesh(path);
    else
      io::read_cloud_data(path);
    ADD_FAILURE() << path << ": no IOError";
  } catch (const IOError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << "expected '" << what << "' in: " << msg;
  }
}

io::CloudData organised_cloud() {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  io::CloudData d;
  d.width = 5;
  d.height = 4;
  d.points.resize(20, 3);
  d.normals.resize(20, 3);
  d.colors.resize(20, 3);
  for (int i = 0; i < 20; ++i) {
    d.points.row(i) << g(rng), g(rng), g(rng);
    d.normals.row(i) = Eigen::RowVector3d(g(rng), g(rng), g(rng)).normalized();
    d.colors.row(i) << static_cast<std::uint8_t>(rng() % 256), static_cast<std::uint8_t>(rng() % 256),
        static_cast<std::uint8_t>(rng() % 256);
    d.labels.push_back(static_cast<std::uint32_t>(i * 11 + 1));
  }
  d.points(6, 2) = std::nan("");
  d.points(13, 0) = std::numeric_limits<double>::infinity();
  d.sensor_pose.translation() << 0.1, -0.2, 0.3;
  return d;
}

struct Format {
  const char* ext;
  bool binary, compressed;
};

class RoundTrip : public testing::TestWithParam<Format> {};

}  // namespace

TEST_P(RoundTrip, PointsNormalsColoursLabelsAndOrganisation) {
  const Format f = GetParam();
  const std::string path = temp(std::string("rt_") + (f.binary ? "b" : "a") + (f.compressed ? "c" : "") + f.ext);
  const io::CloudData d = organised_cloud();
  io::write_cloud_data(path, d, f.binary, f.compressed);

  const io::CloudData all = io::read_cloud_data(path, true);
  ASSERT_EQ(all.points.rows(), 20);
  EXPECT_EQ(all.width, 5);
  EXPECT_EQ(all.height, 4);
  EXPECT_TRUE(all.organized());
  ASSERT_EQ(all.normals.rows(), 20);
  ASSERT_EQ(all.colors.rows(), 20);
  ASSERT_EQ(all.labels.size(), 20u);
  // PLY ascii goes through PCL's writer with 6 significant digits; everything else is float32.
  const double tol = std::string(f.ext) == ".ply" && !f.binary ? 5e-6 : 1e-6;
  for (int i = 0; i < 20; ++i) {
    if (i == 6 || i == 13) {
      EXPECT_FALSE(all.points.row(i).allFinite()) << i;
      continue;
    }
    EXPECT_LT((all.points.row(i) - d.points.row(i)).cwiseAbs().maxCoeff(), tol * 4) << i;
    EXPECT_LT((all.normals.row(i) - d.normals.row(i)).cwiseAbs().maxCoeff(), tol) << i;
    EXPECT_EQ(all.colors.row(i), d.colors.row(i)) << i;
    EXPECT_EQ(all.labels[static_cast<std::size_t>(i)], d.labels[static_cast<std::size_t>(i)]) << i;
  }

  const io::CloudData valid = io::read_cloud_data(path);
  ASSERT_EQ(valid.points.rows(), 18);
  std::vector<int> expected;
  for (int i = 0; i < 20; ++i)
    if (i != 6 && i != 13) expected.push_back(i);
  EXPECT_EQ(valid.indices, expected);
  for (Eigen::Index r = 0; r < valid.points.rows(); ++r)
    EXPECT_LT((valid.points.row(r) - d.points.row(valid.indices[static_cast<std::size_t>(r)])).norm(), 1e-5);
  EXPECT_EQ(io::read_cloud(path).rows(), 18);
  if (std::string(f.ext) == ".pcd") {
    EXPECT_LT((valid.sensor_pose.translation() - Eigen::Vector3d(0.1, -0.2, 0.3)).norm(), 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(IO, RoundTrip,
                         testing::Values(Format{".pcd", false, false}, Format{".pcd", true, false},
                                         Format{".pcd", true, true}, Format{".ply", false, false},
                                         Format{".ply", true, false}),
                         [](const testing::TestParamInfo<Format>& i) {
                           return std::string(i.param.ext + 1) + (i.param.binary ? "_binary" : "_ascii") +
                                  (i.param.compressed ? "_compressed" : "");
                         });

TEST(IO, WriteCloudPointsOnlyAndWithNormals) {
  Cloud p(3, 3), n(3, 3);
  p << 0, 0, 1, 0.5, -0.25, 2, 1e-3, 2e-3, 3e-3;
  n << 0, 0, 1, 0, 1, 0, 1, 0, 0;
  for (const char* ext : {".pcd", ".ply"}) {
    const std::string a = temp(std::string("plain") + ext), b = temp(std::string("normals") + ext);
    io::write_cloud(a, p);
    io::write_cloud(b, p, &n, false);
    const io::CloudData da = io::read_cloud_data(a), db = io::read_cloud_data(b);
    EXPECT_LT((da.points - p).cwiseAbs().maxCoeff(), 1e-7) << ext;
    EXPECT_EQ(da.normals.rows(), 0) << ext;
    EXPECT_EQ(da.labels.size(), 0u);
    EXPECT_FALSE(da.organized());
    EXPECT_LT((db.normals - n).cwiseAbs().maxCoeff(), 1e-6) << ext;
  }
  const Cloud wrong(2, 3);
  EXPECT_THROW(io::write_cloud(temp("x.pcd"), p, &wrong), std::invalid_argument);
  EXPECT_THROW(io::write_cloud(temp("x.xyz"), p), IOError);
  EXPECT_THROW(io::write_cloud("/nonexistent_dir_graspxfer/x.pcd", p), IOError);
}

TEST(IO, EmptyCloudRoundTrips) {
  for (const char* ext : {".pcd", ".ply"}) {
    const std::string path = temp(std::string("empty_cloud") + ext);
    io::write_cloud(path, Cloud(0, 3));
    EXPECT_EQ(io::read_cloud(path).rows(), 0) << ext;
  }
}

TEST(IO, HandWrittenAsciiFiles) {
  const std::string pcd = temp("hand.pcd");
  write_text(pcd,
             "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
             "WIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
             "1 2 3 20\nnan nan nan 0\n4 5 6 30\n7 8 9 31\n");
  const io::CloudData d = io::read_cloud_data(pcd);
  ASSERT_EQ(d.points.rows(), 3);
  EXPECT_EQ(d.indices, (std::vector<int>{0, 2, 3}));
  EXPECT_EQ(d.labels, (std::vector<std::uint32_t>{20, 30, 31}));
  EXPECT_EQ(d.points(2, 1), 8.0);
  EXPECT_EQ(d.width, 2);
  EXPECT_EQ(d.height, 2);

  // PLY with nx/ny/nz, uchar colours, a double coordinate and a custom label name.
  const std::string ply = temp("hand.ply");
  write_text(ply,
             "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 2\nproperty double x\nproperty float y\n"
             "property float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\n"
             "property uchar green\nproperty uchar blue\nproperty uchar segmentation\nend_header\n"
             "0.125 1 2 0 0 1 10 20 30 4\n-1 -2 -3 1 0 0 255 0 7 5\n");
  const io::CloudData p = io::read_cloud_data(ply, false, "segmentation");
  ASSERT_EQ(p.points.rows(), 2);
  EXPECT_EQ(p.points(0, 0), 0.125);
  EXPECT_EQ(p.points(1, 2), -3.0);
  ASSERT_EQ(p.normals.rows(), 2);
  EXPECT_EQ(p.normals(1, 0), 1.0);
  ASSERT_EQ(p.colors.rows(), 2);
  EXPECT_EQ(int(p.colors(0, 1)), 20);
  EXPECT_EQ(int(p.colors(1, 2)), 7);
  EXPECT_EQ(p.labels, (std::vector<std::uint32_t>{4, 5}));
}

TEST(IO, MalformedFilesRaiseIOErrorNamingTheFile) {
  std::mt19937 rng(5);
  std::string noise(4096, '\0');
  for (char& c : noise) c = static_cast<char>(rng() & 0xff);
  for (const char* ext : {".pcd", ".ply"}) {
    const std::string path = temp(std::string("random") + ext);
    write_text(path, noise);
    expect_io_error(path, "not a P");
  }
  write_text(temp("random.obj"), noise);
  expect_io_error(temp("random.obj"), "not a text OBJ file", true);

  write_text(temp("empty.pcd"), "");
  expect_io_error(temp("empty.pcd"), "empty file");
  expect_io_error(temp("missing.pcd"), "no such file");
  write_text(temp("cloud.xyz"), "1 2 3\n");
  expect_io_error(temp("cloud.xyz"), "unknown extension '.xyz'");
  expect_io_error(temp("cloud.xyz"), "unknown mesh extension", true);

  const std::string head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  // A header that lies about the point count, in each encoding.
  write_text(temp("lie_ascii.pcd"), head + "WIDTH 5\nHEIGHT 1\nPOINTS 5\nDATA ascii\n1 2 3\n4 5 6\n");
  expect_io_error(temp("lie_ascii.pcd"), "truncated ascii body: 2 data lines");
  write_text(temp("lie_ascii_more.pcd"), head + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n4 5 6\n");
  expect_io_error(temp("lie_ascii_more.pcd"), "more data lines than POINTS 1");
  write_text(temp("lie_wh.pcd"), head + "WIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA ascii\n");
  expect_io_error(temp("lie_wh.pcd"), "does not match POINTS 5");
  write_text(temp("bad_token.pcd"), head + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 two 3\n");
  expect_io_error(temp("bad_token.pcd"), "'two' is not a number");
  write_text(temp("bad_count.pcd"), head + "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
  expect_io_error(temp("bad_count.pcd"), "has 2 values, the header says 3");
  write_text(temp("no_data.pcd"), head + "WIDTH 1\nHEIGHT 1\nPOINTS 1\n");
  expect_io_error(temp("no_data.pcd"), "no DATA line");
  write_text(temp("no_xyz.pcd"),
             "FIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_io_error(temp("no_xyz.pcd"), "no 'x' field");
  write_text(temp("bad_size.pcd"), "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_io_error(temp("bad_size.pcd"), "SIZE must be 1, 2, 4 or 8");
  write_text(temp("mismatch.pcd"), "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expect_io_error(temp("mismatch.pcd"), "FIELDS has 3 entries");
  write_text(temp("bad_data.pcd"), head + "WIDTH 1\nPOINTS 1\nDATA zip\n");
  expect_io_error(temp("bad_data.pcd"), "DATA must be ascii, binary or binary_compressed");
  write_text(temp("huge.pcd"),
             head + "WIDTH 4000000000\nHEIGHT 4000000000\nPOINTS 16000000000000000000\nDATA binary\n");
  expect_io_error(temp("huge.pcd"), "PCD header");

  // Binary bodies: lying POINTS, truncation, corrupt compressed data.
  Cloud p = Cloud::Random(100, 3);
  io::write_cloud(temp("good.pcd"), p, nullptr, true, false);
  io::write_cloud(temp("good_c.pcd"), p, nullptr, true, true);
  io::write_cloud(temp("good.ply"), p, nullptr, true);
  const std::string bin = slurp(temp("good.pcd"));
  const std::size_t data = bin.find("DATA binary\n") + 12;
  // The file with its WIDTH and POINTS lines claiming n points instead of 100 (same length).
  auto claiming = [](std::string pcd, const std::string& n) {
    pcd.replace(pcd.find("WIDTH 100"), 9, "WIDTH " + n);
    pcd.replace(pcd.find("POINTS 100"), 10, "POINTS " + n);
    return pcd;
  };
  write_text(temp("lie_binary.pcd"), claiming(bin, "900").substr(0, data + 1200));
  expect_io_error(temp("lie_binary.pcd"), "truncated binary body: the header promises 900 points");
  write_text(temp("trunc_binary.pcd"), bin.substr(0, data + 600));
  expect_io_error(temp("trunc_binary.pcd"), "truncated binary body");
  write_text(temp("lie_binary_less.pcd"), claiming(bin, " 10"));
  expect_io_error(temp("lie_binary_less.pcd"), "points of data but the header says POINTS 10");

  const std::string comp = slurp(temp("good_c.pcd"));
  const std::size_t cdata = comp.find("DATA binary_compressed\n") + 23;
  write_text(temp("trunc_c.pcd"), comp.substr(0, cdata + 40));
  expect_io_error(temp("trunc_c.pcd"), "truncated binary_compressed body");
  write_text(temp("trunc_c2.pcd"), comp.substr(0, cdata + 5));
  expect_io_error(temp("trunc_c2.pcd"), "no size words");
  std::string corrupt = comp;
  for (std::size_t i = cdata + 8; i < corrupt.size(); ++i) corrupt[i] = static_cast<char>(rng() & 0xff);
  write_text(temp("corrupt_c.pcd"), corrupt);
  expect_io_error(temp("corrupt_c.pcd"), "corrupt");
  write_text(temp("lie_c.pcd"), claiming(comp, "101"));
  expect_io_error(temp("lie_c.pcd"), "the header's 101 points need");

  const std::string ply = slurp(temp("good.ply"));
  write_text(temp("trunc.ply"), ply.substr(0, ply.size() - 100));
  expect_io_error(temp("trunc.ply"), "truncated binary body: element 'vertex'");
  write_text(temp("noend.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n");
  expect_io_error(temp("noend.ply"), "no end_header");
  write_text(temp("badfmt.ply"), "ply\nformat text 1.0\nend_header\n");
  expect_io_error(temp("badfmt.ply"), "format must be");
  write_text(temp("noz.ply"),
             "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
  expect_io_error(temp("noz.ply"), "no scalar 'z' property");
  const std::string ascii_head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  write_text(temp("short.ply"), ascii_head + "end_header\n1 2 3\n4 5 6\n");
  expect_io_error(temp("short.ply"), "element 'vertex' ends after 2 of 3 items");
  write_text(temp("badnum.ply"), ascii_head + "end_header\n1 2 3\n4 x 6\n7 8 9\n");
  expect_io_error(temp("badnum.ply"), "'x' is not a number");
  write_text(temp("extra.ply"), ascii_head + "end_header\n1 2 3\n4 5 6 7\n7 8 9\n");
  expect_io_error(temp("extra.ply"), "expected 3");

  // Meshes.
  const std::string tri =
      ascii_head + "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  write_text(temp("bad_face.ply"), tri + "3 0 1 7\n");
  expect_io_error(temp("bad_face.ply"), "refers to vertex 7 of 3", true);
  write_text(temp("short_face.ply"), tri + "3 0 1\n");
  expect_io_error(temp("short_face.ply"), "too few values", true);
  write_text(temp("bad_face.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
  expect_io_error(temp("bad_face.obj"), "line 4: face refers to vertex 4 of 3", true);
  write_text(temp("bad_v.obj"), "v 0 0\n");
  expect_io_error(temp("bad_v.obj"), "line 1: a vertex needs 3 coordinates", true);
  write_text(temp("bad_idx.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
  expect_io_error(temp("bad_idx.obj"), "bad face index", true);
  write_text(temp("unknown.obj"), "v 0 0 0\nfoo bar\n");
  expect_io_error(temp("unknown.obj"), "unknown OBJ statement", true);
  write_text(temp("novert.obj"), "# nothing\n");
  expect_io_error(temp("novert.obj"), "no vertices", true);
}

TEST(IO, EveryByteTruncationOfSmallFilesIsHandled) {
  // Cutting a valid file anywhere must give an IOError or a valid (shorter) cloud, never a crash.
  Cloud p = Cloud::Random(7, 3);
  const Cloud n = Cloud::Random(7, 3);
  const Format formats[] = {{".pcd", false, false},
                            {".pcd", true, false},
                            {".pcd", true, true},
                            {".ply", false, false},
                            {".ply", true, false}};
  int errors = 0;
  for (const Format& f : formats) {
    const std::string good = temp(std::string("cut_src") + f.ext);
    io::write_cloud(good, p, &n, f.binary, f.compressed);
    const std::string bytes = slurp(good);
    for (std::size_t len = 0; len < bytes.size(); len += 7) {
      const std::string cut = temp(std::string("cut") + f.ext);
      write_text(cut, bytes.substr(0, len));
      try {
        const io::CloudData d = io::read_cloud_data(cut);
        EXPECT_LE(d.points.rows(), 7);
      } catch (const IOError&) {
        ++errors;
      }
    }
  }
  EXPECT_GT(errors, 50);
}

TEST(IO, MeshReadersAgree) {
  // A unit square as a quad (fan-split into two triangles) in every mesh format.
  const std::string obj = temp("square.obj");
  // Faces before vertices (as in the YCB files), v/vt/vn corners, a negative index.
  write_text(obj,
             "# square\nmtllib x.mtl\nf 1/1/1 2/2/1 3/3/1 4/4/1\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\n"
             "vn 0 0 1\nusemtl m\ns off\nf -4//1 -3//1 -1//1\n");
  const io::Mesh m = io::read_mesh(obj, 2.0);
  ASSERT_EQ(m.vertices.rows(), 4);
  ASSERT_EQ(m.triangles.rows(), 3);
  EXPECT_EQ(m.triangles.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.triangles.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.triangles.row(2), Eigen::RowVector3i(0, 1, 3));
  EXPECT_EQ(m.vertices(2, 0), 2.0);

  for (const char* ext : {".ply", ".obj"})
    for (bool binary : {true, false}) {
      const std::string path = temp(std::string("mesh_rt") + (binary ? "b" : "a") + ext);
      io::write_mesh(path, m, binary);
      const io::Mesh r = io::read_mesh(path);
      EXPECT_EQ(r.triangles, m.triangles) << path;
      EXPECT_LT((r.vertices - m.vertices).cwiseAbs().maxCoeff(), 1e-6) << path;
    }

  const std::string ply = temp("quad.ply");
  write_text(ply,
             "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 1\nproperty uchar red\nproperty list uchar int vertex_indices\nend_header\n"
             "0 0 0\n1 0 0\n1 1 0\n0 1 0\n255 4 0 1 2 3\n");
  const io::Mesh q = io::read_mesh(ply, 0.001);
  ASSERT_EQ(q.triangles.rows(), 2);
  EXPECT_EQ(q.triangles.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_DOUBLE_EQ(q.vertices(1, 0), 0.001);
  EXPECT_THROW(io::read_mesh(ply, 0.0), std::invalid_argument);
}

TEST(IO, SampleSurfaceIsAreaWeightedDeterministicAndOnTheSurface) {
  // Two squares in z = 0 and z = 1; the second has 3x the area.
  io::Mesh m;
  m.vertices.resize(8, 3);
  const double s = std::sqrt(3.0);
  m.vertices << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, s, 0, 1, s, s, 1, 0, s, 1;
  m.triangles.resize(5, 3);
  m.triangles << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7, 4, 4, 5;  // the last one is degenerate
  Cloud normals;
  const Cloud p = io::sample_surface(m, 40000, 9, &normals);
  ASSERT_EQ(p.rows(), 40000);
  ASSERT_EQ(normals.rows(), 40000);
  int top = 0;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    const bool up = std::abs(p(i, 2) - 1.0) < 1e-12;
    ASSERT_TRUE(up || p(i, 2) == 0.0);
    top += up;
    const double side = up ? s : 1.0;
    ASSERT_TRUE(p(i, 0) >= 0 && p(i, 0) <= side + 1e-12 && p(i, 1) >= 0 && p(i, 1) <= side + 1e-12);
    ASSERT_NEAR(normals(i, 2), 1.0, 1e-12);
  }
  EXPECT_NEAR(top / 40000.0, 0.75, 0.01);
  EXPECT_EQ(io::sample_surface(m, 500, 9), p.topRows(500));
  EXPECT_NE(io::sample_surface(m, 500, 10), p.topRows(500));
  EXPECT_EQ(io::sample_surface(m, 0, 1).rows(), 0);
  EXPECT_THROW(io::sample_surface(m, -1, 1), std::invalid_argument);
  io::Mesh bad = m;
  bad.triangles(0, 0) = 8;
  EXPECT_THROW(io::sample_surface(bad, 10, 1), std::invalid_argument);
  io::Mesh flat = m;
  flat.triangles.resize(1, 3);
  flat.triangles << 4, 4, 5;
  EXPECT_THROW(io::sample_surface(flat, 10, 1), std::invalid_argument);
}

TEST(IORealData, MosdSceneLabelsAndOrganisation) {
  const std::string path = std::string(GRASPXFER_SHARED_DATA_DIR) + "/scenes/mosd/learn25.pcd";
  if (!exists(path)) GTEST_SKIP() << "shared data not found at " << path;
  const io::CloudData all = io::read_cloud_data(path, true);
  EXPECT_EQ(all.width, 640);
  EXPECT_EQ(all.height, 480);
  ASSERT_EQ(all.points.rows(), 640 * 480);
  ASSERT_EQ(all.labels.size(), all.points.rows());
  // Label 0 marks exactly the NaN points (mOSD README).
  for (Eigen::Index i = 0; i < all.points.rows(); ++i)
    ASSERT_EQ(all.labels[static_cast<std::size_t>(i)] == 0, !all.points.row(i).allFinite()) << i;
  const io::CloudData valid = io::read_cloud_data(path);
  for (Eigen::Index r = 0; r < valid.points.rows(); r += 997)
    EXPECT_EQ(valid.points.row(r), all.points.row(valid.indices[static_cast<std::size_t>(r)]));
}

TEST(IORealData, ObjectMeshesInMetres) {
  const std::string dir = std::string(GRASPXFER_SHARED_DATA_DIR) + "/objects/";
  if (!exists(dir)) GTEST_SKIP() << "shared data not found at " << dir;
  const io::Mesh mug = io::read_mesh(dir + "cups/ycb_025_mug.obj");
  EXPECT_EQ(mug.vertices.rows(), 8188);
  EXPECT_EQ(mug.triangles.rows(), 16384);
  const Eigen::Vector3d size = (mug.vertices.colwise().maxCoeff() - mug.vertices.colwise().minCoeff()).transpose();
  EXPECT_GT(size.maxCoeff(), 0.08);  // a mug is about 12 cm across with its handle
  EXPECT_LT(size.maxCoeff(), 0.15);
  const io::Mesh pliers = io::read_mesh(dir + "pliers/workshop_pliers_mesh_mm.ply", 0.001);
  EXPECT_EQ(pliers.triangles.rows(), 15130);
  const Eigen::Vector3d ps = (pliers.vertices.colwise().maxCoeff() - pliers.vertices.colwise().minCoeff()).transpose();
  EXPECT_GT(ps.maxCoeff(), 0.15);
  EXPECT_LT(ps.maxCoeff(), 0.35);
  // The mm mesh and the part-labelled point file (metres) describe the same object.
  const Cloud pts = io::read_cloud(dir + "pliers/workshop_pliers_points_m.ply");
  const Eigen::Vector3d qs = (pts.colwise().maxCoeff() - pts.colwise().minCoeff()).transpose();
  EXPECT_LT((qs - ps).norm(), 0.01);
}
