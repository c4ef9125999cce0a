#include "core/io/io_detail.hpp"

#include <cmath>
#include <sstream>

namespace graspxfer {
namespace io {
namespace detail {

Mesh read_obj(const std::string& path, const std::string& s) {
  static const char* known[] = {"vt",        "vn",     "vp",       "l",        "p",    "o",      "g",      "s",
                                "usemtl",    "mtllib", "cstype",   "deg",      "bmat", "step",   "curv",   "curv2",
                                "surf",      "parm",   "trim",     "hole",     "scrv", "sp",     "end",    "con",
                                "mg",        "bevel",  "c_interp", "d_interp", "lod",  "maplib", "usemap", "shadow_obj",
                                "trace_obj", "ctech",  "stech",    "call",     "csh"};
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> tris;
  std::vector<std::size_t> face_line;
  std::vector<long long> corners;
  Lines lines(s, 0);
  std::string_view line;
  while (lines.next(line)) {
    if (has_binary_bytes(line)) fail(path, "line " + std::to_string(lines.number()) + ": not a text OBJ file");
    const auto t = tokens(line);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string where = "line " + std::to_string(lines.number()) + ": ";
    if (t[0] == "v") {
      if (t.size() < 4) fail(path, where + "a vertex needs 3 coordinates");
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k)
        if (!parse_number(t[static_cast<std::size_t>(k) + 1], p[k]))
          fail(path, where + "bad vertex coordinate " + show(t[static_cast<std::size_t>(k) + 1]));
      v.push_back(p);
    } else if (t[0] == "f") {
      if (t.size() < 4) fail(path, where + "a face needs at least 3 vertices");
      corners.clear();
      for (std::size_t k = 1; k < t.size(); ++k) {
        const std::string_view idx = t[k].substr(0, t[k].find('/'));
        long long i = 0;
        const auto r = std::from_chars(idx.data(), idx.data() + idx.size(), i);
        if (r.ec != std::errc() || r.ptr != idx.data() + idx.size() || i == 0)
          fail(path, where + "bad face index " + show(t[k]));
        // Negative indices count back from the vertices read so far; positive ones may refer to later lines.
        corners.push_back(i < 0 ? static_cast<long long>(v.size()) + i : i - 1);
        if (corners.back() < 0) fail(path, where + "face index " + show(t[k]) + " refers before the first vertex");
      }
      for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
        if (std::max({corners[0], corners[k], corners[k + 1]}) > std::numeric_limits<int>::max())
          fail(path, where + "face index too large");
        tris.emplace_back(static_cast<int>(corners[0]), static_cast<int>(corners[k]), static_cast<int>(corners[k + 1]));
        face_line.push_back(lines.number());
      }
    } else if (std::none_of(std::begin(known), std::end(known), [&](const char* k) { return t[0] == k; })) {
      fail(path, where + "unknown OBJ statement " + show(t[0]));
    }
  }
  if (v.empty()) fail(path, "OBJ file has no vertices");
  Mesh m;
  m.vertices.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (std::size_t i = 0; i < v.size(); ++i) m.vertices.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
  m.triangles.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t i = 0; i < tris.size(); ++i) {
    if (tris[i].maxCoeff() >= static_cast<int>(v.size()))
      fail(path, "line " + std::to_string(face_line[i]) + ": face refers to vertex " +
                     std::to_string(tris[i].maxCoeff() + 1) + " of " + std::to_string(v.size()));
    m.triangles.row(static_cast<Eigen::Index>(i)) = tris[i].transpose();
  }
  return m;
}

}  // namespace detail
}  // namespace io
}  // namespace graspxfer
