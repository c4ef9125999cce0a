#include "core/io/io_detail.hpp"

#include "core/detail/pcl_bridge.hpp"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace graspxfer {
namespace io {

using ::graspxfer::detail::quiet_pcl;
namespace detail {

namespace {

const pcl::PCLPointField* field(const pcl::PCLPointCloud2& c, const std::string& name) {
  for (const auto& f : c.fields)
    if (f.name == name) return &f;
  return nullptr;
}

// Value k of field f at point i, as double, whatever the stored type.
double value(const pcl::PCLPointCloud2& c, std::size_t i, const pcl::PCLPointField& f, std::size_t k = 0) {
  const std::size_t w = c.width ? c.width : 1;
  const std::size_t off = (i / w) * c.row_step + (i % w) * c.point_step + f.offset + k * pcl::getFieldSize(f.datatype);
  const std::uint8_t* p = c.data.data() + off;
  switch (f.datatype) {
    case pcl::PCLPointField::INT8: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case pcl::PCLPointField::UINT8: {
      std::uint8_t v;
      std::memcpy(&v, p, 1);
      return v;
    }
    case pcl::PCLPointField::INT16: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::INT32: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::UINT32: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case pcl::PCLPointField::FLOAT64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    default:
      return std::numeric_limits<double>::quiet_NaN();
  }
}

std::uint32_t bits32(const pcl::PCLPointCloud2& c, std::size_t i, const pcl::PCLPointField& f) {
  const std::size_t w = c.width ? c.width : 1;
  const std::size_t off = (i / w) * c.row_step + (i % w) * c.point_step + f.offset;
  std::uint32_t v = 0;
  std::memcpy(&v, c.data.data() + off, 4);
  return v;
}

bool fits(const pcl::PCLPointCloud2& c) {
  const std::size_t w = c.width ? c.width : 1;
  const std::size_t n = static_cast<std::size_t>(c.width) * c.height;
  if (n == 0) return true;
  for (const auto& f : c.fields) {
    const std::size_t end = f.offset + pcl::getFieldSize(f.datatype) * std::max<std::uint32_t>(f.count, 1);
    if (end > c.point_step) return false;
  }
  return ((n - 1) / w) * c.row_step + ((n - 1) % w + 1) * c.point_step <= c.data.size();
}

}  // namespace

CloudData from_blob(const std::string& path, const pcl::PCLPointCloud2& c, bool keep_invalid,
                    const std::string& label_field) {
  if (!fits(c)) fail(path, "PCL returned a cloud whose fields do not fit its data");
  const auto *fx = field(c, "x"), *fy = field(c, "y"), *fz = field(c, "z");
  if (!fx || !fy || !fz) fail(path, "the cloud has no x, y, z fields");
  const pcl::PCLPointField* fn[3] = {field(c, "normal_x"), field(c, "normal_y"), field(c, "normal_z")};
  if (!fn[0]) fn[0] = field(c, "nx"), fn[1] = field(c, "ny"), fn[2] = field(c, "nz");
  const bool has_normals = fn[0] && fn[1] && fn[2];
  const pcl::PCLPointField* packed = field(c, "rgb");
  if (!packed) packed = field(c, "rgba");
  if (packed && pcl::getFieldSize(packed->datatype) != 4) packed = nullptr;
  const pcl::PCLPointField* fc[3] = {field(c, "red"), field(c, "green"), field(c, "blue")};
  const bool has_colors = packed || (fc[0] && fc[1] && fc[2]);
  const pcl::PCLPointField* fl = label_field.empty() ? nullptr : field(c, label_field);

  CloudData d;
  d.width = static_cast<int>(c.width);
  d.height = static_cast<int>(c.height);
  const std::size_t n = static_cast<std::size_t>(c.width) * c.height;
  d.indices.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (keep_invalid ||
        (std::isfinite(value(c, i, *fx)) && std::isfinite(value(c, i, *fy)) && std::isfinite(value(c, i, *fz))))
      d.indices.push_back(static_cast<int>(i));
  }
  const Eigen::Index m = static_cast<Eigen::Index>(d.indices.size());
  d.points.resize(m, 3);
  if (has_normals) d.normals.resize(m, 3);
  if (has_colors) d.colors.resize(m, 3);
  if (fl) d.labels.resize(static_cast<std::size_t>(m));
  for (Eigen::Index r = 0; r < m; ++r) {
    const std::size_t i = static_cast<std::size_t>(d.indices[static_cast<std::size_t>(r)]);
    d.points.row(r) << value(c, i, *fx), value(c, i, *fy), value(c, i, *fz);
    if (has_normals) d.normals.row(r) << value(c, i, *fn[0]), value(c, i, *fn[1]), value(c, i, *fn[2]);
    if (has_colors) {
      if (packed) {
        const std::uint32_t v = bits32(c, i, *packed);
        d.colors.row(r) << static_cast<std::uint8_t>((v >> 16) & 0xff), static_cast<std::uint8_t>((v >> 8) & 0xff),
            static_cast<std::uint8_t>(v & 0xff);
      } else {
        for (int k = 0; k < 3; ++k) {
          double v = value(c, i, *fc[k]);
          // Float colours (Open3D) are in [0, 1]; integer ones in [0, 255].
          if (fc[k]->datatype == pcl::PCLPointField::FLOAT32 || fc[k]->datatype == pcl::PCLPointField::FLOAT64)
            v *= 255.0;
          v = std::isfinite(v) ? std::clamp(std::round(v), 0.0, 255.0) : 0.0;
          d.colors(r, k) = static_cast<std::uint8_t>(v);
        }
      }
    }
    if (fl) {
      const double v = value(c, i, *fl);
      d.labels[static_cast<std::size_t>(r)] =
          std::isfinite(v) && v >= 0 && v <= 4294967295.0 ? static_cast<std::uint32_t>(v) : 0u;
    }
  }
  return d;
}

// ------------------------------------------------------------------ writing

pcl::PCLPointCloud2 to_blob(const CloudData& d) {
  const Eigen::Index n = d.points.rows();
  const bool has_normals = d.normals.rows() > 0, has_colors = d.colors.rows() > 0, has_labels = !d.labels.empty();
  if (has_normals && d.normals.rows() != n)
    throw std::invalid_argument("normals: expected " + std::to_string(n) + " rows, got " +
                                std::to_string(d.normals.rows()));
  if (has_colors && d.colors.rows() != n)
    throw std::invalid_argument("colors: expected " + std::to_string(n) + " rows, got " +
                                std::to_string(d.colors.rows()));
  if (has_labels && static_cast<Eigen::Index>(d.labels.size()) != n)
    throw std::invalid_argument("labels: expected " + std::to_string(n) + " entries, got " +
                                std::to_string(d.labels.size()));
  pcl::PCLPointCloud2 c;
  std::uint32_t off = 0;
  const auto add = [&](const std::string& name, std::uint8_t type) {
    pcl::PCLPointField f;
    f.name = name;
    f.offset = off;
    f.datatype = type;
    f.count = 1;
    c.fields.push_back(f);
    off += 4;
  };
  for (const char* a : {"x", "y", "z"}) add(a, pcl::PCLPointField::FLOAT32);
  if (has_normals)
    for (const char* a : {"normal_x", "normal_y", "normal_z"}) add(a, pcl::PCLPointField::FLOAT32);
  // PCL's PLY writer turns a packed "rgb" into red/green/blue uchar properties.
  if (has_colors) add("rgb", pcl::PCLPointField::FLOAT32);
  if (has_labels) add("label", pcl::PCLPointField::UINT32);
  c.point_step = off;
  const bool organised = d.height > 1 && d.width > 0 && static_cast<Eigen::Index>(d.width) * d.height == n;
  c.width = organised ? static_cast<std::uint32_t>(d.width) : static_cast<std::uint32_t>(n);
  c.height = organised ? static_cast<std::uint32_t>(d.height) : 1u;
  c.row_step = c.point_step * c.width;
  c.is_dense = d.points.allFinite();
  c.data.resize(static_cast<std::size_t>(n) * c.point_step);
  for (Eigen::Index i = 0; i < n; ++i) {
    std::uint8_t* p = c.data.data() + static_cast<std::size_t>(i) * c.point_step;
    float v[6];
    for (int k = 0; k < 3; ++k) v[k] = static_cast<float>(d.points(i, k));
    std::memcpy(p, v, 12);
    std::size_t o = 12;
    if (has_normals) {
      for (int k = 0; k < 3; ++k) v[k] = static_cast<float>(d.normals(i, k));
      std::memcpy(p + o, v, 12);
      o += 12;
    }
    if (has_colors) {
      const std::uint32_t rgb =
          (std::uint32_t{d.colors(i, 0)} << 16) | (std::uint32_t{d.colors(i, 1)} << 8) | std::uint32_t{d.colors(i, 2)};
      std::memcpy(p + o, &rgb, 4);
      o += 4;
    }
    if (has_labels) std::memcpy(p + o, &d.labels[static_cast<std::size_t>(i)], 4);
  }
  return c;
}

void write_blob(const std::string& path, const pcl::PCLPointCloud2& c, const Eigen::Isometry3d& pose, bool binary,
                bool compressed) {
  quiet_pcl();
  const std::string ext = extension(path);
  if (ext != ".pcd" && ext != ".ply") fail(path, "unknown extension '" + ext + "' (expected .pcd or .ply)");
  const Eigen::Vector3f t = pose.translation().cast<float>();
  const Eigen::Vector4f origin(t.x(), t.y(), t.z(), 0.0f);
  const Eigen::Quaternionf q(pose.linear().cast<float>());
  AtomicFile out(path);
  try {
    if (ext == ".pcd" && binary) {
      // In memory, then written with checked writes: PCL's own binary writer sizes the file
      // sparsely and writes through mmap, which dies of SIGBUS on a full disk.
      pcl::PCDWriter w;
      if (compressed) {
        std::ostringstream os;
        if (w.writeBinaryCompressed(os, c, origin, q) < 0) fail(path, "could not encode the cloud");
        out.write(os.str());
      } else {
        std::string header = w.generateHeaderBinary(c, origin, q);
        if (header.find("DATA binary") == std::string::npos) header += "DATA binary\n";
        out.write(header);
        out.write(std::string_view(reinterpret_cast<const char*>(c.data.data()), c.data.size()));
      }
    } else {
      // PCL's stream writers do not check their writes: they fill the temporary, and the cloud
      // read back from it must be the one written before it replaces the file.
      int rc = -1;
      if (ext == ".pcd") {
        rc = pcl::PCDWriter().writeASCII(out.temp_path(), c, origin, q, 9);
      } else if (c.data.empty()) {
        // PCL's PLY writer refuses an empty cloud; an empty vertex element is still a valid PLY file.
        std::ofstream f(out.temp_path(), std::ios::binary | std::ios::trunc);
        f << "ply\nformat " << (binary ? "binary_little_endian" : "ascii")
          << " 1.0\ncomment graspxfer\nelement vertex 0\nproperty float x\nproperty float y\nproperty float "
             "z\nend_header\n";
        f.close();
        rc = f ? 0 : -1;
      } else {
        rc = pcl::PLYWriter().write(out.temp_path(), c, origin, q, binary, false);
      }
      if (rc < 0) fail(path, "could not write the file");
      pcl::PCLPointCloud2 back;
      Eigen::Vector4f o;
      Eigen::Quaternionf r;
      int version = 0;
      const int read = ext == ".pcd" ? pcl::PCDReader().read(out.temp_path(), back, o, r, version)
                                     : pcl::PLYReader().read(out.temp_path(), back, o, r, version);
      if (read < 0 || back.width * back.height != c.width * c.height) fail(path, short_write_reason(path));
    }
  } catch (const IOError&) {
    throw;
  } catch (const std::exception& e) {
    fail(path, std::string("could not write: ") + e.what());
  }
  out.commit();
}

}  // namespace detail
}  // namespace io
}  // namespace graspxfer
