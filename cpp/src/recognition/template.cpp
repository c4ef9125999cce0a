// Templates: checking, making and teaching them, and the database as a list in memory. Its
// files: manifest.cpp (the JSON) and store.cpp (load and the crash-safe save).
#include "graspxfer/recognition/templates.hpp"

#include "core/detail/pcl_bridge.hpp"
#include "recognition/templates_detail.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace graspxfer {
namespace templates_detail {

bool spread_enough(const CloudRef& cloud) {
  if (cloud.rows() == 0) return false;
  const Cloud stored = cloud.cast<float>().cast<double>();
  const Eigen::RowVector3d mean = stored.colwise().mean();
  const double rms = std::sqrt((stored.rowwise() - mean).rowwise().squaredNorm().mean());
  return rms > 1e-6;
}

Cloud estimate_normals(const CloudRef& cloud, const Eigen::Vector3d* viewpoint, int k) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr pc = detail::to_pcl(cloud);
  const Eigen::Vector3d centroid = cloud.colwise().mean().transpose();
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(pc);
  ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
  ne.setKSearch(std::min<int>(k, static_cast<int>(cloud.rows())));
  pcl::PointCloud<pcl::Normal> nn;
  ne.compute(nn);
  Cloud out(cloud.rows(), 3);
  for (Eigen::Index i = 0; i < cloud.rows(); ++i) {
    Eigen::Vector3d n = nn[static_cast<std::size_t>(i)].getNormalVector3fMap().cast<double>();
    const Eigen::Vector3d p = cloud.row(i).transpose();
    const Eigen::Vector3d out_dir = viewpoint ? Eigen::Vector3d(*viewpoint - p) : Eigen::Vector3d(p - centroid);
    if (!n.allFinite() || n.norm() < 1e-6) n = out_dir.norm() > 0.0 ? out_dir : Eigen::Vector3d::UnitZ();
    n.normalize();
    if (n.dot(out_dir) < 0.0) n = -n;
    out.row(i) = n.transpose();
  }
  return out;
}

}  // namespace templates_detail

using namespace templates_detail;

// ------------------------------------------------------------------ templates

void check_template(const Template& tmpl, const char* name) {
  const std::string where = std::string(name) + " '" + tmpl.name + "'";
  if (tmpl.name.empty()) throw std::invalid_argument(std::string(name) + ": name must not be empty");
  if (tmpl.category.empty()) throw std::invalid_argument(where + ": category must not be empty");
  check_cloud(tmpl.cloud, (where + " cloud").c_str(), kMinTemplatePoints);
  if (!spread_enough(tmpl.cloud))
    throw std::invalid_argument(where + " cloud: all points coincide (RMS radius below 1 micrometre as float32)");
  if (tmpl.normals.rows() != tmpl.cloud.rows()) {
    throw std::invalid_argument(where + " normals: expected " + std::to_string(tmpl.cloud.rows()) +
                                " rows (one per point), got " + std::to_string(tmpl.normals.rows()));
  }
  for (Eigen::Index i = 0; i < tmpl.normals.rows(); ++i) {
    const double len = tmpl.normals.row(i).norm();
    if (!std::isfinite(len) || std::abs(len - 1.0) > kNormalTol) {
      std::ostringstream m;
      m << where << " normals: row " << i << " is not a unit vector (length " << len << ")";
      throw std::invalid_argument(m.str());
    }
  }
  if (!(tmpl.min_rigid_coverage <= 1.0)) {
    std::ostringstream m;
    m << where << " min_rigid_coverage: must be at most 1 (negative: the recognition option applies), got "
      << tmpl.min_rigid_coverage;
    throw std::invalid_argument(m.str());
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < tmpl.grasps.size(); ++i) {
    const Grasp& g = tmpl.grasps[i];
    const std::string gw = where + " grasps[" + std::to_string(i) + "]";
    if (g.name.empty()) throw std::invalid_argument(gw + ": name must not be empty");
    if (!names.insert(g.name).second) throw std::invalid_argument(gw + ": duplicate grasp name '" + g.name + "'");
    check_grasp(g, gw.c_str());
  }
}

Template make_template(const std::string& category, const std::string& name, const CloudRef& cloud,
                       const std::vector<Grasp>& grasps, const Cloud& normals) {
  check_cloud(cloud, "cloud", kMinTemplatePoints);
  Template t;
  t.category = category;
  t.name = name;
  t.cloud = cloud;
  if (normals.rows() > 0) {
    if (normals.rows() != cloud.rows())
      throw std::invalid_argument("normals: expected " + std::to_string(cloud.rows()) + " rows, got " +
                                  std::to_string(normals.rows()));
    t.normals = normals;
  } else {
    t.normals = estimate_normals(cloud);
  }
  t.grasps = grasps;
  check_template(t, "template");
  return t;
}

Template teach_template(const std::string& category, const std::string& name, const CloudRef& cloud_camera,
                        const std::vector<Grasp>& grasps_camera, const Cloud& normals_camera) {
  check_cloud(cloud_camera, "cloud_camera", kMinTemplatePoints);
  Template t;
  t.category = category;
  t.name = name;
  const Eigen::Vector3d centroid = cloud_camera.colwise().mean().transpose();
  // Object frame = camera axes at the centroid: T_object_camera is a pure translation.
  Eigen::Isometry3d T_object_camera = Eigen::Isometry3d::Identity();
  T_object_camera.translation() = -centroid;
  t.cloud = cloud_camera.rowwise() - centroid.transpose();
  if (normals_camera.rows() > 0) {
    if (normals_camera.rows() != cloud_camera.rows())
      throw std::invalid_argument("normals_camera: expected " + std::to_string(cloud_camera.rows()) + " rows, got " +
                                  std::to_string(normals_camera.rows()));
    t.normals = normals_camera.rowwise().normalized();
  } else {
    const Eigen::Vector3d camera_origin = Eigen::Vector3d::Zero();
    t.normals = estimate_normals(cloud_camera, &camera_origin);
  }
  for (const Grasp& g : grasps_camera) {
    Grasp o = g;
    o.pose = T_object_camera * g.pose;
    t.grasps.push_back(std::move(o));
  }
  check_template(t, "template");
  return t;
}

Template teach_template(const std::string& category, const std::string& name, const CloudRef& cloud_camera,
                        const std::vector<Grasp>& grasps_base, const Eigen::Isometry3d& T_base_camera,
                        const Cloud& normals_camera) {
  check_pose(T_base_camera.matrix(), "T_base_camera");
  const Eigen::Isometry3d T_camera_base = T_base_camera.inverse();
  std::vector<Grasp> in_camera;
  for (const Grasp& g : grasps_base) {
    Grasp c = g;
    c.pose = T_camera_base * g.pose;
    in_camera.push_back(std::move(c));
  }
  return teach_template(category, name, cloud_camera, in_camera, normals_camera);
}
void TemplateDatabase::add(Template tmpl) {
  check_template(tmpl, "template");
  if (find(tmpl.name) >= 0)
    throw std::invalid_argument("template: name '" + tmpl.name + "' is already in the database");
  templates_.push_back(std::move(tmpl));
}

bool TemplateDatabase::remove(const std::string& name) {
  const int i = find(name);
  if (i < 0) return false;
  templates_.erase(templates_.begin() + i);
  return true;
}

int TemplateDatabase::find(const std::string& name) const {
  for (std::size_t i = 0; i < templates_.size(); ++i)
    if (templates_[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> TemplateDatabase::categories() const {
  std::vector<std::string> out;
  for (const auto& t : templates_)
    if (std::find(out.begin(), out.end(), t.category) == out.end()) out.push_back(t.category);
  return out;
}

}  // namespace graspxfer
