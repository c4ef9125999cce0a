// STL triangle meshes (binary and ASCII), parsed from bytes already read: read_mesh() and the
// robot's link meshes (files or the library's embedded copies).
#include "core/io/io_detail.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <tuple>
#include <vector>

namespace graspxfer::io {
namespace detail {
namespace {

constexpr std::uint64_t kMaxStlTriangles = 4'000'000;  // 200 MB binary: far beyond any link or part mesh

// Corners are merged by exact coordinates (STL stores every triangle's corners on their own).
class VertexMerger {
 public:
  int add(float x, float y, float z) {
    const auto [it, fresh] = index_.try_emplace(std::make_tuple(x, y, z), static_cast<int>(vertices_.size()));
    if (fresh) vertices_.push_back({x, y, z});
    return it->second;
  }
  Mesh mesh(const std::vector<std::array<int, 3>>& faces) const {
    Mesh m;
    m.vertices.resize(static_cast<Eigen::Index>(vertices_.size()), 3);
    for (std::size_t i = 0; i < vertices_.size(); ++i)
      for (int k = 0; k < 3; ++k)
        m.vertices(static_cast<Eigen::Index>(i), k) = vertices_[i][static_cast<std::size_t>(k)];
    m.triangles.resize(static_cast<Eigen::Index>(faces.size()), 3);
    for (std::size_t i = 0; i < faces.size(); ++i)
      for (int k = 0; k < 3; ++k) m.triangles(static_cast<Eigen::Index>(i), k) = faces[i][static_cast<std::size_t>(k)];
    return m;
  }

 private:
  std::map<std::tuple<float, float, float>, int> index_;
  std::vector<std::array<float, 3>> vertices_;
};

Mesh binary_stl(const std::string& name, std::string_view s, std::uint32_t count) {
  VertexMerger merger;
  std::vector<std::array<int, 3>> faces;
  faces.reserve(count);
  for (std::uint32_t t = 0; t < count; ++t) {
    const char* rec = s.data() + 84 + 50 * static_cast<std::size_t>(t);
    std::array<int, 3> f{};
    for (int k = 0; k < 3; ++k) {
      float v[3];
      std::memcpy(v, rec + 12 + 12 * k, sizeof v);
      for (float c : v)
        if (!std::isfinite(c)) fail(name, "STL triangle " + std::to_string(t) + " has a non-finite corner");
      f[static_cast<std::size_t>(k)] = merger.add(v[0], v[1], v[2]);
    }
    faces.push_back(f);
  }
  return merger.mesh(faces);
}

Mesh ascii_stl(const std::string& name, std::string_view s) {
  VertexMerger merger;
  std::vector<std::array<int, 3>> faces;
  std::array<int, 3> f{};
  int corners = 0;
  std::size_t line_no = 0;
  for (std::size_t pos = 0; pos < s.size();) {
    std::size_t end = s.find('\n', pos);
    if (end == std::string_view::npos) end = s.size();
    const std::string_view line = s.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const auto tok = tokens(line);
    if (tok.empty()) continue;
    const std::string key = lower(std::string(tok[0]));
    if (key == "vertex") {
      double v[3];
      if (tok.size() != 4 || !parse_number(tok[1], v[0]) || !parse_number(tok[2], v[1]) || !parse_number(tok[3], v[2]))
        fail(name, "ASCII STL line " + std::to_string(line_no) + ": expected 'vertex x y z', got " + show(line));
      for (double c : v)
        if (!std::isfinite(c) || std::abs(c) > 3.0e38)
          fail(name, "ASCII STL line " + std::to_string(line_no) + ": a non-finite or out-of-range coordinate");
      if (corners == 3)
        fail(name, "ASCII STL line " + std::to_string(line_no) + ": a facet with more than three vertices");
      f[static_cast<std::size_t>(corners++)] =
          merger.add(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
    } else if (key == "endfacet") {
      if (corners != 3) fail(name, "ASCII STL line " + std::to_string(line_no) + ": a facet without three vertices");
      faces.push_back(f);
      corners = 0;
      if (faces.size() > kMaxStlTriangles) fail(name, "more than 4 000 000 triangles");
    } else if (key != "solid" && key != "facet" && key != "outer" && key != "endloop" && key != "endsolid") {
      fail(name, "ASCII STL line " + std::to_string(line_no) + ": unexpected " + show(line));
    }
  }
  if (faces.empty()) fail(name, "ASCII STL has no facet");
  return merger.mesh(faces);
}

}  // namespace
}  // namespace detail

Mesh parse_stl(std::string_view s, const std::string& name) {
  using namespace detail;
  // Binary: an 80-byte header, a little-endian triangle count, 50 bytes per triangle. Some binary
  // files start their header with "solid" too, so the size decides first.
  if (s.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, s.data() + 80, 4);
    if (84 + 50 * static_cast<std::uint64_t>(count) == s.size()) {
      if (count == 0) fail(name, "binary STL has no triangle");
      if (count > kMaxStlTriangles) fail(name, "more than 4 000 000 triangles");
      return binary_stl(name, s, count);
    }
  }
  const std::size_t skip = s.find_first_not_of(" \t\r\n");
  const std::string_view head = s.substr(0, 4096);
  const bool text = std::none_of(head.begin(), head.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u == 0 || (u < 32 && c != '\t' && c != '\r' && c != '\n');
  });
  if (skip != std::string_view::npos && text && lower(std::string(s.substr(skip, 5))) == "solid")
    return ascii_stl(name, s);
  if (s.size() >= 84) {
    std::uint32_t count = 0;
    std::memcpy(&count, s.data() + 80, 4);
    fail(name, "not an STL file: a binary STL of " + std::to_string(count) + " triangles is " +
                   std::to_string(84 + 50 * static_cast<std::uint64_t>(count)) + " bytes, this one is " +
                   std::to_string(s.size()));
  }
  fail(name, "not an STL file (" + std::to_string(s.size()) + " bytes, too short for a binary STL, no 'solid' header)");
}

}  // namespace graspxfer::io
