#pragma once
/// Templates: one example object of a category with the grasps a person taught on it, and the
/// on-disk database of templates.
///
/// Database layout (a folder a person can read and edit):
///   <dir>/templates.json          versioned manifest (schema below)
///   <dir>/<name>-<hash>.pcd       one cloud per template: x y z normal_x normal_y normal_z, metres
///                                 (binary PCD, float32, through graspxfer::io)
/// A manifest may also name a .ply cloud (x y z [nx ny nz]); clouds without normals get them
/// estimated on load (15 nearest neighbours, facing away from the centroid). Manifest, schema_version 1:
///   { "format": "graspxfer-templates", "schema_version": 1, "units": "m",
///     "templates": [ { "name": "mug_a", "category": "cup", "cloud": "mug_a-1f2e3d4c.pcd",
///                      "grasps": [ { "name": "rim", "width": 0.03, "tags": ["task: handover"],
///                                    "position": [x, y, z],                   // metres
///                                    "rotation": [[r00, r01, r02], [..], [..]] } ] } ] }
/// "position" and "rotation" form T_object_grasp (gripper frame: y = closing axis, z = approach).

#include <graspxfer/core/grasp.hpp>
#include <graspxfer/core/types.hpp>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace graspxfer {

/// The format version written by TemplateDatabase::save and the newest one load accepts.
constexpr int kTemplateSchemaVersion = 1;
/// Fewest points a template cloud may have: registration of fewer is meaningless.
constexpr Eigen::Index kMinTemplatePoints = 20;

/// One example object of a category, in its own object frame.
struct Template {
  std::string category;       ///< e.g. "cup"; several templates may share one
  std::string name;           ///< unique within a database
  Cloud cloud;                ///< surface points, object frame, metres
  Cloud normals;              ///< unit outward normals, one per point of `cloud`
  std::vector<Grasp> grasps;  ///< taught grasps, pose = T_object_grasp
  /// How much of an object this template's rigid (similarity) fit must cover for the template to
  /// call it known (RecognitionOptions::min_rigid_coverage, which applies while this is negative).
  /// calibrate_rigid_coverage() sets it from example scans of the category: a category that bends
  /// or articulates far (cables, toys with joints) gets a low floor, a rigid one a high floor.
  double min_rigid_coverage = -1.0;
};

/// Throws std::invalid_argument naming `name` and the field at fault unless the template is
/// usable: non-empty category and name, a finite cloud of at least kMinTemplatePoints points,
/// finite unit normals of the same count, grasps with unique names, rigid poses and positive widths.
void check_template(const Template& tmpl, const char* name);

/// A template from a cloud already in its object frame (grasps as T_object_grasp). Normals are
/// estimated (15 nearest neighbours, facing away from the centroid) unless `normals` is given.
/// Throws std::invalid_argument unless the result passes check_template.
Template make_template(const std::string& category, const std::string& name, const CloudRef& cloud,
                       const std::vector<Grasp>& grasps = {}, const Cloud& normals = Cloud());

/// Teaching from a camera view: `cloud_camera` is the object in the camera frame and every
/// grasp pose is T_camera_grasp. The object frame is the camera frame moved to the cloud's
/// centroid. Normals are estimated (towards the camera) unless `normals_camera` is given.
Template teach_template(const std::string& category, const std::string& name, const CloudRef& cloud_camera,
                        const std::vector<Grasp>& grasps_camera, const Cloud& normals_camera = Cloud());

/// Teaching with grasps recorded in the robot base frame (kinesthetic teaching): every grasp
/// pose is T_base_grasp, and T_base_camera places the camera that saw `cloud_camera`.
Template teach_template(const std::string& category, const std::string& name, const CloudRef& cloud_camera,
                        const std::vector<Grasp>& grasps_base, const Eigen::Isometry3d& T_base_camera,
                        const Cloud& normals_camera = Cloud());

/// An ordered collection of templates with unique names: plain data (what recognition derives
/// from the templates, a Recognizer prepares and keeps; recognition.hpp).
class TemplateDatabase {
 public:
  TemplateDatabase() = default;
  /// Reads and validates `dir`/templates.json and every cloud it names. Throws IOError when a
  /// file cannot be read or parsed and ConfigError when a value is invalid, naming file and field.
  /// A save into `dir` running meanwhile is safe: the load sees the old database or the new one.
  static TemplateDatabase load(const std::string& dir);
  /// Writes the database into `dir` (created if missing) atomically: clouds go to new files,
  /// then the manifest is replaced by a rename, so an interrupted save leaves the previous
  /// database loadable and unchanged. The manifest records the cloud files save() wrote
  /// ("own_clouds"); only those are ever replaced or removed (the ones the new manifest no longer
  /// names), never a file someone else wrote, whatever its name. No link is written through.
  /// Throws IOError.
  void save(const std::string& dir) const;

  /// Appends a template; throws std::invalid_argument if it is invalid or its name is taken.
  void add(Template tmpl);
  /// Removes the template called `name`; returns whether there was one.
  bool remove(const std::string& name);
  const std::vector<Template>& templates() const { return templates_; }
  std::size_t size() const { return templates_.size(); }
  bool empty() const { return templates_.empty(); }
  /// The template at `index`; throws std::out_of_range.
  const Template& at(std::size_t index) const { return templates_.at(index); }
  /// The index of the template called `name`, or -1.
  int find(const std::string& name) const;
  /// The distinct categories, in order of first appearance.
  std::vector<std::string> categories() const;

 private:
  static TemplateDatabase parse(const std::string& manifest_text, const std::string& dir);
  std::vector<Template> templates_;
};

}  // namespace graspxfer
