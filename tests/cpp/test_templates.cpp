#include <gtest/gtest.h>
#include <graspxfer/recognition/templates.hpp>

#include <sys/resource.h>

#include <csignal>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

using namespace graspxfer;
namespace fs = std::filesystem;

namespace {

Cloud sphere(int n, double r, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g;
  Cloud p(n, 3);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d v(g(rng), g(rng), g(rng));
    p.row(i) = r * v.normalized().transpose();
  }
  return p;
}

Grasp grasp(const std::string& name, double angle, const Eigen::Vector3d& t, double width) {
  Grasp g;
  g.name = name;
  g.pose.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  g.pose.translation() = t;
  g.width = width;
  g.tags = {"task: handover", "avoid: " + name};
  return g;
}

Template sample_template(const std::string& category, const std::string& name, std::uint32_t seed) {
  Template t;
  t.category = category;
  t.name = name;
  t.cloud = sphere(120, 0.04 + 0.001 * seed, seed);
  t.normals = t.cloud.rowwise().normalized();
  t.grasps = {grasp("top", 0.3 + seed, {0.0, 0.0, 0.04}, 0.03), grasp("side", 1.1 * seed, {0.04, 0.0, 0.0}, 0.05)};
  return t;
}

TemplateDatabase make_db() {
  TemplateDatabase db;
  db.add(sample_template("cup", "mug a", 1));
  db.add(sample_template("cup", "mug/b", 2));
  db.add(sample_template("wrench", "wrench_1", 3));
  return db;
}

// A fresh, empty folder per test.
fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("graspxfer_test_templates_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream out(p);
  out << s;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_ascii_pcd(const fs::path& p, const Cloud& pts) {
  std::ofstream out(p);
  out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << pts.rows()
      << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << pts.rows() << "\nDATA ascii\n";
  for (Eigen::Index i = 0; i < pts.rows(); ++i) out << pts(i, 0) << " " << pts(i, 1) << " " << pts(i, 2) << "\n";
}

// Clouds are stored as float32: equal to ~1e-8 m after the first save, bit-exact after that.
void expect_same(const TemplateDatabase& a, const TemplateDatabase& b, double cloud_tol = 1e-8) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Template &x = a.at(i), &y = b.at(i);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.category, y.category);
    ASSERT_EQ(x.cloud.rows(), y.cloud.rows());
    ASSERT_EQ(x.normals.rows(), y.normals.rows());
    EXPECT_LE((x.cloud - y.cloud).cwiseAbs().maxCoeff(), cloud_tol);
    EXPECT_LE((x.normals - y.normals).cwiseAbs().maxCoeff(), 10 * cloud_tol);
    ASSERT_EQ(x.grasps.size(), y.grasps.size());
    for (std::size_t k = 0; k < x.grasps.size(); ++k) {
      EXPECT_EQ(x.grasps[k].name, y.grasps[k].name);
      EXPECT_EQ(x.grasps[k].tags, y.grasps[k].tags);
      EXPECT_EQ(x.grasps[k].width, y.grasps[k].width);
      EXPECT_LT((x.grasps[k].pose.matrix() - y.grasps[k].pose.matrix()).cwiseAbs().maxCoeff(), 1e-15);
    }
  }
}

// A one-template manifest with one grasp whose fields can be replaced, for the malformed cases.
struct Manifest {
  std::string schema = "\"schema_version\": 1";
  std::string name = "\"name\": \"t\"";
  std::string cloud = "\"cloud\": \"t.pcd\"";
  std::string grasp_name = "\"name\": \"g\"";
  std::string width = "\"width\": 0.03";
  std::string position = "\"position\": [0, 0, 0.01]";
  std::string rotation = "\"rotation\": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]";
  std::string extra_grasp;
  std::string extra_template;
  std::string text() const {
    return "{ \"format\": \"graspxfer-templates\", " + schema + ", \"templates\": [ { " + name +
           ", \"category\": \"cup\", " + cloud + ", \"grasps\": [ { " + grasp_name + ", " + width + ", " + position +
           ", " + rotation + " }" + extra_grasp + " ] }" + extra_template + " ] }";
  }
};

// Loads a database written from `m` (plus a valid cloud t.pcd) and returns the error message.
template <class E>
std::string load_error(const Manifest& m, const std::string& tag) {
  const fs::path dir = scratch("bad_" + tag);
  write_ascii_pcd(dir / "t.pcd", sphere(60, 0.05, 7));
  write_text(dir / "templates.json", m.text());
  try {
    TemplateDatabase::load(dir.string());
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << tag << ": " << e.what();
    return "";
  }
  ADD_FAILURE() << "no exception for " << tag;
  return "";
}

#define EXPECT_CONTAINS(hay, needle) \
  EXPECT_NE(std::string(hay).find(needle), std::string::npos) << "'" << (hay) << "' lacks '" << (needle) << "'"

}  // namespace

TEST(Templates, SaveLoadRoundTripIsExact) {
  const fs::path dir = scratch("roundtrip");
  const TemplateDatabase db = make_db();
  db.save(dir.string());
  const TemplateDatabase back = TemplateDatabase::load(dir.string());
  expect_same(db, back);
  // What was loaded saves and loads again bit for bit, under the same file names.
  const fs::path dir2 = scratch("roundtrip2");
  back.save(dir2.string());
  expect_same(back, TemplateDatabase::load(dir2.string()), 0.0);
  back.save(dir.string());
  EXPECT_EQ(read_text(dir / "templates.json"), read_text(dir2 / "templates.json"));
  EXPECT_EQ(back.categories(), (std::vector<std::string>{"cup", "wrench"}));
  EXPECT_EQ(back.find("mug/b"), 1);
  EXPECT_EQ(back.find("nope"), -1);
  // The manifest is plain, readable JSON; one cloud file per template; no temporaries left.
  const std::string manifest = read_text(dir / "templates.json");
  EXPECT_CONTAINS(manifest, "\"schema_version\": 1");
  EXPECT_CONTAINS(manifest, "\"task: handover\"");
  int clouds = 0, others = 0;
  for (const auto& e : fs::directory_iterator(dir)) (e.path().extension() == ".pcd" ? clouds : others)++;
  EXPECT_EQ(clouds, 3);
  EXPECT_EQ(others, 1);
}

TEST(Templates, SavingAgainReplacesOnlyItsOwnFiles) {
  const fs::path dir = scratch("resave");
  TemplateDatabase db = make_db();
  db.save(dir.string());
  write_text(dir / "notes.txt", "a person's notes");
  db.remove("mug a");
  Template changed = sample_template("wrench", "wrench_2", 9);
  db.add(changed);
  db.save(dir.string());
  const TemplateDatabase back = TemplateDatabase::load(dir.string());
  expect_same(db, back);
  int clouds = 0;
  for (const auto& e : fs::directory_iterator(dir)) clouds += e.path().extension() == ".pcd";
  EXPECT_EQ(clouds, 3);  // the removed template's cloud is gone
  EXPECT_EQ(read_text(dir / "notes.txt"), "a person's notes");
}

TEST(Templates, LoadsAHandWrittenManifestWithAPlyCloudWithoutNormals) {
  const fs::path dir = scratch("ply");
  const Cloud pts = sphere(80, 0.05, 3);
  {
    std::ofstream out(dir / "ball.ply");
    out << "ply\nformat ascii 1.0\nelement vertex " << pts.rows()
        << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    for (Eigen::Index i = 0; i < pts.rows(); ++i) out << pts(i, 0) << " " << pts(i, 1) << " " << pts(i, 2) << "\n";
  }
  // A rotation written with 4 decimals is accepted and projected onto the nearest rotation.
  write_text(dir / "templates.json", R"({"schema_version": 1, "templates": [{"name": "ball", "category": "ball",
      "cloud": "ball.ply", "grasps": [{"name": "g", "width": 0.05, "position": [0, 0, 0],
      "rotation": [[0.7071, -0.7071, 0], [0.7071, 0.7071, 0], [0, 0, 1]]}]}]})");
  const TemplateDatabase db = TemplateDatabase::load(dir.string());
  ASSERT_EQ(db.size(), 1u);
  const Template& t = db.at(0);
  ASSERT_EQ(t.cloud.rows(), 80);
  EXPECT_LT((t.cloud - pts).cwiseAbs().maxCoeff(), 1e-6);
  // Estimated normals point outwards on a sphere.
  for (Eigen::Index i = 0; i < t.cloud.rows(); ++i) EXPECT_GT(t.normals.row(i).dot(t.cloud.row(i).normalized()), 0.95);
  const Eigen::Matrix3d R = t.grasps[0].pose.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_NEAR(R(0, 0), std::sqrt(0.5), 1e-4);
  EXPECT_TRUE(t.grasps[0].tags.empty());
}

TEST(Templates, MalformedDatabasesAreRejectedNamingTheField) {
  // One manifest part replaced by a bad one: the ConfigError names the field and says why.
  struct Case {
    std::string Manifest::*part;
    const char* text;
    const char* dir;
    std::vector<const char*> says;
  };
  const Case cases[] = {
      {&Manifest::schema, "\"schema_version\": 2", "version", {"templates.json", "schema_version", "not supported"}},
      {&Manifest::schema, "\"schemaversion\": 1", "noversion", {"schemaversion: unknown field"}},
      {&Manifest::rotation,
       "\"rotation\": [[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]",
       "ortho",
       {"templates[0].grasps[0].rotation", "not a rotation"}},
      {&Manifest::rotation,
       "\"rotation\": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]",
       "det",
       {"templates[0].grasps[0].rotation", "det = -1"}},
      {&Manifest::rotation, "\"rotation\": [[1, 0, 0], [0, 1, 0]]", "rows", {"templates[0].grasps[0].rotation"}},
      {&Manifest::width, "\"width\": -0.01", "width", {"templates[0].grasps[0].width", "positive"}},
      {&Manifest::width, "\"width\": 0", "width0", {"templates[0].grasps[0].width"}},
      {&Manifest::width, "\"witdh\": 0.03", "typo", {"templates[0].grasps[0].witdh: unknown field"}},
      {&Manifest::position, "\"position\": [0, 0]", "position", {"templates[0].grasps[0].position"}},
      {&Manifest::position, "\"position\": [0, \"a\", 0]", "position_type", {"templates[0].grasps[0].position[1]"}},
      {&Manifest::extra_grasp,
       ", { \"name\": \"g\", \"width\": 0.02, \"position\": [0, 0, 0], \"rotation\": [[1, 0, 0], [0, 1, 0], [0, 0, 1]] "
       "}",
       "dupgrasp",
       {"templates[0].grasps[1].name: duplicate grasp name 'g'"}},
      {&Manifest::extra_template,
       ", { \"name\": \"t\", \"category\": \"cup\", \"cloud\": \"t.pcd\", \"grasps\": [] }",
       "duptemplate",
       {"templates[1].name: duplicate template name 't'"}},
      {&Manifest::name, "\"name\": \"\"", "emptyname", {"templates[0].name: must not be empty"}},
      {&Manifest::cloud, "\"cloud\": \"../t.pcd\"", "escape", {"templates[0].cloud: must stay inside"}},
  };
  for (const Case& c : cases) {
    Manifest m;
    m.*c.part = c.text;
    const auto e = load_error<ConfigError>(m, c.dir);
    for (const char* s : c.says) EXPECT_CONTAINS(e, s);
  }
  {
    Manifest m;
    m.cloud = "\"cloud\": \"missing.pcd\"";
    const auto e = load_error<IOError>(m, "missing");
    EXPECT_CONTAINS(e, "missing.pcd");
    EXPECT_CONTAINS(e, "no such cloud file");
  }
  {
    // Invalid JSON.
    const fs::path dir = scratch("syntax");
    write_text(dir / "templates.json", "{ \"schema_version\": 1, ");
    try {
      TemplateDatabase::load(dir.string());
      ADD_FAILURE() << "no exception";
    } catch (const IOError& e) {
      EXPECT_CONTAINS(e.what(), "templates.json: not valid JSON");
    }
    EXPECT_THROW(TemplateDatabase::load((dir / "nowhere").string()), IOError);
  }
}

TEST(Templates, MalformedCloudsAreRejectedNamingTheFile) {
  {
    const fs::path dir = scratch("nan");
    Cloud pts = sphere(60, 0.05, 1);
    pts(17, 1) = std::numeric_limits<double>::quiet_NaN();
    write_ascii_pcd(dir / "t.pcd", pts);
    write_text(dir / "templates.json", Manifest().text());
    try {
      TemplateDatabase::load(dir.string());
      ADD_FAILURE() << "no exception";
    } catch (const ConfigError& e) {
      EXPECT_CONTAINS(e.what(), "t.pcd");
      EXPECT_CONTAINS(e.what(), "point 17 is not finite");
    }
  }
  {
    const fs::path dir = scratch("small");
    write_ascii_pcd(dir / "t.pcd", sphere(5, 0.05, 1));
    write_text(dir / "templates.json", Manifest().text());
    try {
      TemplateDatabase::load(dir.string());
      ADD_FAILURE() << "no exception";
    } catch (const ConfigError& e) {
      EXPECT_CONTAINS(e.what(), "t.pcd: points: has 5 points");
      EXPECT_CONTAINS(e.what(), "templates[0].cloud");
    }
  }
  {
    const fs::path dir = scratch("badnormals");
    std::ofstream out(dir / "t.pcd");
    out << "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nCOUNT 1 1 1 1 1 "
           "1\n"
        << "WIDTH 30\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 30\nDATA ascii\n";
    const Cloud pts = sphere(30, 0.05, 2);
    for (int i = 0; i < 30; ++i)
      out << pts(i, 0) << " " << pts(i, 1) << " " << pts(i, 2) << " 0 0 " << (i == 4 ? 2 : 1) << "\n";
    out.close();
    write_text(dir / "templates.json", Manifest().text());
    try {
      TemplateDatabase::load(dir.string());
      ADD_FAILURE() << "no exception";
    } catch (const ConfigError& e) {
      EXPECT_CONTAINS(e.what(), "t.pcd: normal_x normal_y normal_z: normal of point 4 is not a unit vector");
    }
  }
  {
    const fs::path dir = scratch("garbage");
    write_text(dir / "t.pcd", "this is not a point cloud\n");
    write_text(dir / "templates.json", Manifest().text());
    EXPECT_THROW(TemplateDatabase::load(dir.string()), IOError);
  }
}

TEST(Templates, InterruptedSaveLeavesTheOldDatabaseIntact) {
  const fs::path dir = scratch("interrupted");
  const TemplateDatabase old_db = make_db();
  old_db.save(dir.string());
  const std::string old_manifest = read_text(dir / "templates.json");
  std::set<std::string> old_files;
  for (const auto& e : fs::directory_iterator(dir)) old_files.insert(e.path().filename().string());

  TemplateDatabase new_db;
  new_db.add(sample_template("ball", "ball_1", 11));
  Template big = sample_template("ball", "ball_2", 12);
  big.cloud = sphere(3000, 0.05, 12);
  big.normals = big.cloud.rowwise().normalized();
  new_db.add(big);
  new_db.add(sample_template("ball", "ball_3", 13));

  // 1) The disk fills up midway through the clouds: the first (3 kB) is written, the second
  //    (72 kB) is not. A file size limit plays the full disk (EFBIG instead of ENOSPC).
  {
    struct rlimit old_limit {};
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
    const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
    struct rlimit limit = old_limit;
    limit.rlim_cur = 32 * 1024;
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &limit), 0);
    EXPECT_THROW(new_db.save(dir.string()), IOError);
    ::setrlimit(RLIMIT_FSIZE, &old_limit);
    std::signal(SIGXFSZ, old_handler);
  }
  expect_same(old_db, TemplateDatabase::load(dir.string()));
  EXPECT_EQ(read_text(dir / "templates.json"), old_manifest);
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) files.insert(e.path().filename().string());
  EXPECT_EQ(files, old_files);  // the first new cloud was cleaned up again

  // 2) Every cloud is written but the manifest cannot be (it is a link, never written through):
  //    still the old database, and the new clouds are removed again.
  fs::rename(dir / "templates.json", dir / "real.json");
  fs::create_symlink("real.json", dir / "templates.json");
  EXPECT_THROW(new_db.save(dir.string()), IOError);
  fs::remove(dir / "templates.json");
  fs::rename(dir / "real.json", dir / "templates.json");
  expect_same(old_db, TemplateDatabase::load(dir.string()));
  files.clear();
  for (const auto& e : fs::directory_iterator(dir)) files.insert(e.path().filename().string());
  EXPECT_EQ(files, old_files);

  // 3) Once nothing is in the way, the save goes through.
  new_db.save(dir.string());
  expect_same(new_db, TemplateDatabase::load(dir.string()));
}

TEST(Templates, TeachingFromCameraAndBaseFramesAgree) {
  const Cloud cam = (sphere(100, 0.04, 5).rowwise() + Eigen::RowVector3d(0.1, -0.05, 0.6)).eval();
  std::vector<Grasp> in_camera = {grasp("a", 0.4, {0.1, -0.05, 0.56}, 0.03),
                                  grasp("b", -1.2, {0.14, -0.05, 0.6}, 0.04)};
  const Template t = teach_template("ball", "b1", cam, in_camera);
  const Eigen::Vector3d c = cam.colwise().mean().transpose();
  EXPECT_LT(t.cloud.colwise().mean().norm(), 1e-15);
  for (std::size_t i = 0; i < in_camera.size(); ++i) {
    EXPECT_LT((t.grasps[i].pose.translation() - (in_camera[i].pose.translation() - c)).norm(), 1e-15);
    EXPECT_LT((t.grasps[i].pose.linear() - in_camera[i].pose.linear()).cwiseAbs().maxCoeff(), 1e-15);
  }
  // Normals face the camera (at the origin of the camera frame).
  for (Eigen::Index i = 0; i < cam.rows(); ++i) EXPECT_GT(t.normals.row(i).dot(-cam.row(i)), 0.0);

  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  T_base_camera.linear() = Eigen::AngleAxisd(2.0, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
  T_base_camera.translation() << 0.5, 0.2, 0.9;
  std::vector<Grasp> in_base = in_camera;
  for (auto& g : in_base) g.pose = T_base_camera * g.pose;
  const Template tb = teach_template("ball", "b1", cam, in_base, T_base_camera);
  for (std::size_t i = 0; i < in_camera.size(); ++i)
    EXPECT_LT((tb.grasps[i].pose.matrix() - t.grasps[i].pose.matrix()).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(tb.grasps[1].tags, in_camera[1].tags);
}

TEST(Templates, InvalidTemplatesAreRejected) {
  TemplateDatabase db = make_db();
  EXPECT_THROW(db.add(sample_template("cup", "mug a", 5)), std::invalid_argument);  // name taken
  Template t = sample_template("cup", "x", 4);
  t.grasps[1].width = -1.0;
  try {
    check_template(t, "template");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_CONTAINS(e.what(), "grasps[1]");
    EXPECT_CONTAINS(e.what(), "width");
  }
  t = sample_template("cup", "x", 4);
  t.normals.conservativeResize(10, 3);
  EXPECT_THROW(check_template(t, "template"), std::invalid_argument);
  t = sample_template("cup", "x", 4);
  t.cloud.conservativeResize(kMinTemplatePoints - 1, 3);
  t.normals.conservativeResize(kMinTemplatePoints - 1, 3);
  EXPECT_THROW(check_template(t, "template"), std::invalid_argument);
  t = sample_template("", "x", 4);
  EXPECT_THROW(check_template(t, "template"), std::invalid_argument);
  t = sample_template("cup", "x", 4);
  t.grasps[0].pose.linear() *= 1.1;
  EXPECT_THROW(check_template(t, "template"), std::invalid_argument);
  EXPECT_TRUE(db.remove("mug a"));
  EXPECT_FALSE(db.remove("mug a"));
  EXPECT_EQ(db.size(), 2u);
}
