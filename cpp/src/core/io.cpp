#include "graspxfer/core/io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <sys/stat.h>
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <random>
#include <set>
#include <sstream>

namespace graspxfer {
namespace io {
namespace {

// PCL prints its own diagnostics to stderr; ours go into the exception instead.
void quiet_pcl() {
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
}

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw IOError(path + ": " + what); }

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string extension(const std::string& path) {
  const auto slash = path.find_last_of("/\\");
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return lower(path.substr(dot));
}

std::string read_all(const std::string& path) {
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0) fail(path, "no such file");
  if (S_ISDIR(st.st_mode)) fail(path, "is a directory, not a file");
  // A FIFO or device would block or never end.
  if (!S_ISREG(st.st_mode)) fail(path, "is not a regular file");
  if (static_cast<std::uint64_t>(st.st_size) > (std::uint64_t{4} << 30)) fail(path, "larger than 4 GiB");
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path, "cannot open for reading");
  std::string s;
  s.resize(static_cast<std::size_t>(st.st_size));
  if (!s.empty() && !f.read(&s[0], static_cast<std::streamsize>(s.size()))) fail(path, "read error");
  if (s.empty()) fail(path, "empty file");
  return s;
}

void check_writable(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  struct stat st{};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) fail(path, "directory '" + dir + "' does not exist");
}

// Splits on blanks; the views point into `line`.
std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

bool parse_size(std::string_view s, std::uint64_t& v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_number(std::string_view s, double& v) {
  if (s.empty() || s.size() > 64) return false;
  char buf[65];
  std::memcpy(buf, s.data(), s.size());
  buf[s.size()] = '\0';
  char* end = nullptr;
  v = std::strtod(buf, &end);
  return end == buf + s.size();
}

// Iterates over the lines of s[begin, end) without copying.
class Lines {
 public:
  Lines(const std::string& s, std::size_t begin) : s_(s), pos_(begin) {}
  bool next(std::string_view& line) {
    if (pos_ >= s_.size()) return false;
    const std::size_t nl = s_.find('\n', pos_);
    const std::size_t end = nl == std::string::npos ? s_.size() : nl;
    line = std::string_view(s_).substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = nl == std::string::npos ? s_.size() : nl + 1;
    ++number_;
    return true;
  }
  std::size_t pos() const { return pos_; }
  std::size_t number() const { return number_; }

 private:
  const std::string& s_;
  std::size_t pos_;
  std::size_t number_ = 0;
};

bool has_binary_bytes(std::string_view line) {
  return std::any_of(line.begin(), line.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u == 0 || (u < 32 && c != '\t' && c != '\r');
  });
}

std::string show(std::string_view line) {
  std::string s(line.substr(0, 40));
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126) c = '?';
  return "'" + s + (line.size() > 40 ? "...'" : "'");
}

// ------------------------------------------------------------------ PCD header validation

struct PcdHeader {
  std::vector<std::string> names;
  std::vector<std::uint64_t> sizes, counts;
  std::vector<char> types;
  std::uint64_t width = 0, height = 1, points = 0;
  bool has_points = false;
  std::string data;
  std::size_t data_offset = 0;
  std::uint64_t point_size = 0, values_per_point = 0;
};

PcdHeader check_pcd(const std::string& path, const std::string& s) {
  PcdHeader h;
  Lines lines(s, 0);
  std::string_view line;
  bool any = false, have_width = false, have_fields = false, have_size = false, have_type = false;
  while (lines.next(line)) {
    if (lines.number() > 10000 || has_binary_bytes(line)) fail(path, "not a PCD file (no valid header)");
    const auto t = tokens(line);
    if (t.empty() || t[0][0] == '#') continue;
    const std::string key(t[0]);
    const auto need_args = [&](std::size_t n) {
      if (t.size() < n + 1) fail(path, "header line " + std::to_string(lines.number()) + ": " + key + " needs a value");
    };
    const auto count_of = [&](std::string_view v, const char* what) {
      std::uint64_t x = 0;
      if (!parse_size(v, x))
        fail(path, std::string("header: ") + what + " is not a non-negative integer (" + std::string(v) + ")");
      return x;
    };
    if (key == "VERSION") {
      need_args(1);
    } else if (key == "FIELDS" || key == "COLUMNS") {
      need_args(1);
      for (std::size_t i = 1; i < t.size(); ++i) h.names.emplace_back(t[i]);
      have_fields = true;
    } else if (key == "SIZE") {
      need_args(1);
      for (std::size_t i = 1; i < t.size(); ++i) {
        const auto v = count_of(t[i], "SIZE");
        if (v != 1 && v != 2 && v != 4 && v != 8)
          fail(path, "header: SIZE must be 1, 2, 4 or 8, got " + std::to_string(v));
        h.sizes.push_back(v);
      }
      have_size = true;
    } else if (key == "TYPE") {
      need_args(1);
      for (std::size_t i = 1; i < t.size(); ++i) {
        if (t[i].size() != 1 || (t[i][0] != 'F' && t[i][0] != 'I' && t[i][0] != 'U'))
          fail(path, "header: TYPE must be F, I or U, got '" + std::string(t[i]) + "'");
        h.types.push_back(t[i][0]);
      }
      have_type = true;
    } else if (key == "COUNT") {
      need_args(1);
      for (std::size_t i = 1; i < t.size(); ++i) {
        const auto v = count_of(t[i], "COUNT");
        if (v < 1 || v > (1u << 20)) fail(path, "header: COUNT must be between 1 and 2^20, got " + std::to_string(v));
        h.counts.push_back(v);
      }
    } else if (key == "WIDTH") {
      need_args(1);
      h.width = count_of(t[1], "WIDTH");
      have_width = true;
    } else if (key == "HEIGHT") {
      need_args(1);
      h.height = count_of(t[1], "HEIGHT");
    } else if (key == "VIEWPOINT") {
      if (t.size() != 8) fail(path, "header: VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
      for (std::size_t i = 1; i < 8; ++i) {
        double v = 0;
        if (!parse_number(t[i], v) || !std::isfinite(v))
          fail(path, "header: VIEWPOINT has a bad number '" + std::string(t[i]) + "'");
      }
    } else if (key == "POINTS") {
      need_args(1);
      h.points = count_of(t[1], "POINTS");
      h.has_points = true;
    } else if (key == "DATA") {
      need_args(1);
      h.data = lower(std::string(t[1]));
      h.data_offset = lines.pos();
      break;
    } else {
      if (!any) fail(path, "not a PCD file (first header line " + show(line) + ")");
      fail(path, "unknown PCD header line " + show(line));
    }
    any = true;
  }
  if (h.data.empty()) fail(path, any ? "PCD header has no DATA line" : "not a PCD file (no valid header)");
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    fail(path, "DATA must be ascii, binary or binary_compressed, got '" + h.data + "'");
  if (!have_fields || !have_size || !have_type || !have_width)
    fail(path, "PCD header lacks one of FIELDS, SIZE, TYPE, WIDTH");
  const std::size_t nf = h.names.size();
  if (h.counts.empty()) h.counts.assign(nf, 1);
  if (h.sizes.size() != nf || h.types.size() != nf || h.counts.size() != nf)
    fail(path, "PCD header: FIELDS has " + std::to_string(nf) + " entries but SIZE/TYPE/COUNT have " +
                   std::to_string(h.sizes.size()) + "/" + std::to_string(h.types.size()) + "/" +
                   std::to_string(h.counts.size()));
  for (std::size_t i = 0; i < nf; ++i) {
    if (h.types[i] == 'F' && h.sizes[i] != 4 && h.sizes[i] != 8)
      fail(path, "PCD header: float field '" + h.names[i] + "' must have SIZE 4 or 8");
    h.point_size += h.sizes[i] * h.counts[i];
    h.values_per_point += h.counts[i];
  }
  for (const char* axis : {"x", "y", "z"})
    if (std::find(h.names.begin(), h.names.end(), axis) == h.names.end())
      fail(path, std::string("PCD file has no '") + axis + "' field");
  if (h.width > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) ||
      h.height > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
    fail(path, "PCD header: WIDTH/HEIGHT too large (at most 2^31 - 1)");
  if (!h.has_points) h.points = h.width * h.height;
  if (h.points > (1ull << 40) || h.point_size > (1ull << 22))
    fail(path, "PCD header: POINTS or the point size is absurdly large");
  if (h.width * h.height != h.points)
    fail(path, "PCD header: WIDTH x HEIGHT = " + std::to_string(h.width) + " x " + std::to_string(h.height) +
                   " does not match POINTS " + std::to_string(h.points));

  const std::uint64_t available = s.size() - std::min(s.size(), h.data_offset);
  const std::uint64_t needed = h.points * h.point_size;
  if (h.data == "binary") {
    if (available < needed)
      fail(path, "truncated binary body: the header promises " + std::to_string(h.points) + " points (" +
                     std::to_string(needed) + " bytes) but only " + std::to_string(available) + " bytes follow");
    // A binary_compressed body relabelled binary: its two size words announce the rest of the file.
    if (available >= 8 && needed > 0) {
      std::uint32_t compressed = 0, uncompressed = 0;
      std::memcpy(&compressed, s.data() + h.data_offset, 4);
      std::memcpy(&uncompressed, s.data() + h.data_offset + 4, 4);
      if (uncompressed == needed && compressed + 8ull <= available && compressed + 8ull + 4096 > available &&
          compressed < needed)
        fail(path, "DATA binary, but the body is a binary_compressed (LZF) stream");
    }
    // The body must be exactly POINTS x the point size. PCL's writer adds one page of zeros less
    // the header (its file is 4096 bytes + the data); that padding and nothing else is tolerated:
    // any other size means SIZE, COUNT or POINTS lie.
    if (available != needed) {
      const char* tail = s.data() + h.data_offset + needed;
      const bool zero_tail = std::all_of(tail, s.data() + s.size(), [](char c) { return c == 0; });
      const bool page_padding = zero_tail && s.size() == needed + 4096;
      if (!page_padding)
        fail(path, "binary body holds " + std::to_string(h.point_size ? available / h.point_size : 0) +
                       " points of data but the header says POINTS " + std::to_string(h.points) + " (" +
                       std::to_string(available) + " bytes present, " + std::to_string(needed) +
                       " = POINTS x SIZE x COUNT expected)");
    }
  } else if (h.data == "binary_compressed") {
    if (h.points == 0) return h;
    if (available < 8) fail(path, "truncated binary_compressed body (no size words)");
    std::uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, s.data() + h.data_offset, 4);
    std::memcpy(&uncompressed, s.data() + h.data_offset + 4, 4);
    if (uncompressed != needed)
      fail(path, "binary_compressed body decompresses to " + std::to_string(uncompressed) + " bytes but the header's " +
                     std::to_string(h.points) + " points need " + std::to_string(needed));
    if (compressed == 0 || compressed + 8ull > available)
      fail(path, "truncated binary_compressed body: " + std::to_string(compressed) + " compressed bytes announced, " +
                     std::to_string(available - 8) + " present");
    // LZF cannot expand a byte by more than ~88x; a larger ratio is a corrupt size word.
    if (uncompressed > 100ull * compressed + 1024) fail(path, "binary_compressed size words are inconsistent");
  } else {
    // ascii: one line per point, each with one number per value.
    Lines body(s, h.data_offset);
    std::uint64_t n = 0;
    while (body.next(line)) {
      const auto t = tokens(line);
      if (t.empty()) continue;
      if (n == h.points) fail(path, "ascii body has more data lines than POINTS " + std::to_string(h.points));
      if (t.size() != h.values_per_point)
        fail(path, "ascii point " + std::to_string(n) + " has " + std::to_string(t.size()) +
                       " values, the header says " + std::to_string(h.values_per_point));
      for (const auto& v : t) {
        double x = 0;
        if (!parse_number(v, x))
          fail(path, "ascii point " + std::to_string(n) + ": '" + std::string(v) + "' is not a number");
      }
      ++n;
    }
    if (n < h.points)
      fail(path, "truncated ascii body: " + std::to_string(n) + " data lines, the header says POINTS " +
                     std::to_string(h.points));
  }
  return h;
}

// ------------------------------------------------------------------ PLY header validation

struct PlyProperty {
  std::string name;
  int size = 0;  // bytes of the scalar (or of each list item)
  bool is_float = false;
  bool list = false;
  int count_size = 0;  // bytes of the list length
};
struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> props;
  const PlyProperty* find(const std::string& n) const {
    for (const auto& p : props)
      if (p.name == n) return &p;
    return nullptr;
  }
};
struct PlyHeader {
  std::string format;
  std::int64_t num_cols = -1, num_rows = -1;  // obj_info, -1 when absent
  std::vector<PlyElement> elements;
  const PlyElement* find(const std::string& n) const {
    for (const auto& e : elements)
      if (e.name == n) return &e;
    return nullptr;
  }
};

int ply_type_size(std::string_view t, bool& is_float) {
  is_float = false;
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32") return 4;
  is_float = true;
  if (t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

PlyHeader check_ply(const std::string& path, const std::string& s) {
  PlyHeader h;
  Lines lines(s, 0);
  std::string_view line;
  if (!lines.next(line) || line != "ply")
    fail(path, "not a PLY file (first line is " + show(line) + ", expected 'ply')");
  bool ended = false;
  while (lines.next(line)) {
    if (lines.number() > 10000 || has_binary_bytes(line))
      fail(path, "PLY header is malformed (binary bytes before end_header)");
    const auto t = tokens(line);
    const std::string where = "PLY header line " + std::to_string(lines.number()) + ": ";
    // PCL's header parser splits on blanks and indexes the first word: it asserts (or reads past
    // the end) on an empty or indented line.
    if (t.empty() || line[0] == ' ' || line[0] == '\t') fail(path, where + "empty or indented header line");
    if (t[0] == "comment") continue;
    if (t[0] == "obj_info") {
      // PCL reads num_cols / num_rows as the organisation of the vertices.
      if (t.size() >= 2 && (t[1] == "num_cols" || t[1] == "num_rows")) {
        std::uint64_t v = 0;
        if (t.size() != 3 || !parse_size(t[2], v) || v > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
          fail(path, where + "obj_info " + std::string(t[1]) + " needs a non-negative integer below 2^31");
        (t[1] == "num_cols" ? h.num_cols : h.num_rows) = static_cast<std::int64_t>(v);
      }
      continue;
    }
    if (t[0] == "end_header") {
      ended = true;
      break;
    }
    if (t[0] == "format") {
      if (t.size() != 3 || (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian"))
        fail(path, where + "format must be ascii, binary_little_endian or binary_big_endian");
      h.format = std::string(t[1]);
    } else if (t[0] == "element") {
      PlyElement e;
      if (t.size() != 3 || !parse_size(t[2], e.count)) fail(path, where + "expected 'element <name> <count>'");
      e.name = std::string(t[1]);
      h.elements.push_back(e);
    } else if (t[0] == "property") {
      if (h.elements.empty()) fail(path, where + "property before any element");
      PlyProperty p;
      if (t.size() == 5 && t[1] == "list") {
        bool f = false;
        p.list = true;
        p.count_size = ply_type_size(t[2], f);
        if (p.count_size == 0 || f) fail(path, where + "list length type must be an integer type");
        p.size = ply_type_size(t[3], p.is_float);
        p.name = std::string(t[4]);
      } else if (t.size() == 3) {
        p.size = ply_type_size(t[1], p.is_float);
        p.name = std::string(t[2]);
      } else {
        fail(path, where + "expected 'property <type> <name>' or 'property list <type> <type> <name>'");
      }
      if (p.size == 0) fail(path, where + "unknown property type");
      h.elements.back().props.push_back(p);
    } else {
      fail(path, where + "unknown keyword " + show(t[0]));
    }
  }
  if (!ended) fail(path, "PLY header has no end_header");
  if (h.format.empty()) fail(path, "PLY header has no format line");
  const std::size_t body = lines.pos();
  const std::uint64_t body_bytes = s.size() - std::min<std::uint64_t>(s.size(), body);
  std::set<std::string> element_names;
  for (const auto& e : h.elements) {
    if (!element_names.insert(e.name).second) fail(path, "PLY header declares element '" + e.name + "' twice");
    std::set<std::string> prop_names;
    for (const auto& p : e.props)
      if (!prop_names.insert(p.name).second)
        fail(path, "PLY element '" + e.name + "' declares property '" + p.name + "' twice");
    // Every item takes at least a byte (binary) or a line (ascii): a larger count is a lie.
    if (e.count > 0 && e.props.empty())
      fail(path, "PLY element '" + e.name + "' has " + std::to_string(e.count) + " items but no properties");
    if (e.count > body_bytes)
      fail(path, "PLY element '" + e.name + "' promises " + std::to_string(e.count) + " items, more than the " +
                     std::to_string(body_bytes) + " bytes of the body");
  }
  if (const PlyElement* v = h.find("vertex")) {
    // PCL packs red/green/blue(/alpha) into one field and asserts that they share a type.
    const PlyProperty* colour[4] = {v->find("red"), v->find("green"), v->find("blue"), v->find("alpha")};
    const PlyProperty* first = nullptr;
    for (const PlyProperty* p : colour) {
      if (!p) continue;
      if (p->list) fail(path, "PLY colour property '" + p->name + "' must be a scalar");
      if (!first) first = p;
      if (p->size != first->size || p->is_float != first->is_float)
        fail(path, "PLY colour properties must share one type ('" + first->name + "' and '" + p->name + "' differ)");
    }
    if (first && (!colour[0] || !colour[1] || !colour[2]))
      fail(path, "PLY vertex colour needs all of red, green and blue");
    if (h.num_cols >= 0 || h.num_rows >= 0) {
      // The grid has one cell per vertex, or per range_grid item when there is one (PCL writes
      // organised clouds with invalid points that way).
      const PlyElement* grid = h.find("range_grid");
      const std::uint64_t cells = grid ? grid->count : v->count;
      const std::uint64_t cols = h.num_cols >= 0 ? static_cast<std::uint64_t>(h.num_cols) : cells;
      const std::uint64_t rows = h.num_rows >= 0 ? static_cast<std::uint64_t>(h.num_rows) : 1;
      if (cols * rows != cells)
        fail(path, "PLY obj_info num_cols x num_rows = " + std::to_string(cols) + " x " + std::to_string(rows) +
                       " does not match the " + std::to_string(cells) + (grid ? " range_grid cells" : " vertices"));
    }
  }

  // PCL follows range_grid's vertex indices without checking them.
  const PlyElement* vertex_element = h.find("vertex");
  const std::uint64_t vertices = vertex_element ? vertex_element->count : 0;
  if (h.format == "ascii") {
    Lines b(s, body);
    for (const auto& e : h.elements) {
      const bool grid = e.name == "range_grid";
      for (std::uint64_t i = 0; i < e.count; ++i) {
        std::vector<std::string_view> t;
        do {
          if (!b.next(line))
            fail(path, "truncated ascii body: element '" + e.name + "' ends after " + std::to_string(i) + " of " +
                           std::to_string(e.count) + " items");
          t = tokens(line);
        } while (t.empty());
        std::size_t k = 0;
        for (const auto& p : e.props) {
          std::uint64_t n = 1;
          if (p.list) {
            if (k >= t.size() || !parse_size(t[k], n))
              fail(path, e.name + " " + std::to_string(i) + ": bad list length for '" + p.name + "'");
            ++k;
          }
          if (k > t.size() || n > t.size() - k)
            fail(path, e.name + " " + std::to_string(i) + ": too few values on line " + std::to_string(b.number()));
          if (grid && p.list && n > 1) fail(path, "range_grid " + std::to_string(i) + ": more than one vertex per cell");
          for (std::uint64_t j = 0; j < n; ++j, ++k) {
            double x = 0;
            if (!parse_number(t[k], x))
              fail(path, e.name + " " + std::to_string(i) + ": '" + std::string(t[k]) + "' is not a number");
            if (grid && p.list && !(x >= 0 && x < static_cast<double>(vertices)))
              fail(path, "range_grid " + std::to_string(i) + ": vertex index " + std::string(t[k]) + " is not below " +
                             std::to_string(vertices));
          }
        }
        if (k != t.size())
          fail(path, e.name + " " + std::to_string(i) + ": " + std::to_string(t.size()) + " values on line " +
                         std::to_string(b.number()) + ", expected " + std::to_string(k));
      }
    }
    while (b.next(line))
      if (!tokens(line).empty())
        fail(path, "data after the last declared element (line " + std::to_string(b.number()) + ")");
  } else {
    const bool swap = (h.format == "binary_big_endian");
    std::uint64_t pos = body;
    const std::uint64_t end = s.size();
    for (const auto& e : h.elements) {
      const bool fixed = std::none_of(e.props.begin(), e.props.end(), [](const PlyProperty& p) { return p.list; });
      const auto truncated = [&](std::uint64_t i) {
        fail(path, "truncated binary body: element '" + e.name + "' ends after " + std::to_string(i) + " of " +
                       std::to_string(e.count) + " items");
      };
      if (fixed) {
        std::uint64_t item = 0;
        for (const auto& p : e.props) item += static_cast<std::uint64_t>(p.size);
        if (item > 0 && e.count > (end - pos) / item) truncated((end - pos) / item);
        pos += item * e.count;
        continue;
      }
      for (std::uint64_t i = 0; i < e.count; ++i) {
        for (const auto& p : e.props) {
          if (!p.list) {
            if (pos + static_cast<std::uint64_t>(p.size) > end) truncated(i);
            pos += static_cast<std::uint64_t>(p.size);
            continue;
          }
          if (pos + static_cast<std::uint64_t>(p.count_size) > end) truncated(i);
          unsigned char b[8] = {0};
          std::memcpy(b, s.data() + pos, static_cast<std::size_t>(p.count_size));
          if (swap) std::reverse(b, b + p.count_size);
          std::uint64_t n = 0;
          for (int k = p.count_size - 1; k >= 0; --k) n = (n << 8) | b[k];  // little-endian value
          pos += static_cast<std::uint64_t>(p.count_size);
          if (n > (end - pos) / static_cast<std::uint64_t>(p.size)) truncated(i);
          if (e.name == "range_grid") {
            if (n > 1 || p.is_float) fail(path, "range_grid " + std::to_string(i) + ": expected at most one integer vertex index");
            if (n == 1) {
              unsigned char v[8] = {0};
              std::memcpy(v, s.data() + pos, static_cast<std::size_t>(p.size));
              if (swap) std::reverse(v, v + p.size);
              std::uint64_t idx = 0;
              for (int k = p.size - 1; k >= 0; --k) idx = (idx << 8) | v[k];
              const bool negative = (v[p.size - 1] & 0x80) != 0;  // signed types: any index is >= 0 here
              if (negative || idx >= vertices)
                fail(path, "range_grid " + std::to_string(i) + ": vertex index is not below " + std::to_string(vertices));
            }
          }
          pos += n * static_cast<std::uint64_t>(p.size);
        }
      }
    }
    // Binary bodies end where the last element ends (a trailing newline is tolerated).
    if (end > pos && !(end - pos == 1 && s[pos] == '\n') && !(end - pos == 2 && s[pos] == '\r' && s[pos + 1] == '\n'))
      fail(path, "binary body has " + std::to_string(end - pos) + " bytes after the last declared element");
  }
  return h;
}

// ------------------------------------------------------------------ PCLPointCloud2 access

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
  check_writable(path);
  const Eigen::Vector3f t = pose.translation().cast<float>();
  const Eigen::Vector4f origin(t.x(), t.y(), t.z(), 0.0f);
  const Eigen::Quaternionf q(pose.linear().cast<float>());
  int rc = -1;
  try {
    if (ext == ".pcd") {
      pcl::PCDWriter w;
      if (!binary)
        rc = w.writeASCII(path, c, origin, q, 9);
      else if (compressed)
        rc = w.writeBinaryCompressed(path, c, origin, q);
      else
        rc = w.writeBinary(path, c, origin, q);
    } else if (c.data.empty()) {
      // PCL's PLY writer refuses an empty cloud; an empty vertex element is still a valid PLY file.
      std::ofstream f(path, std::ios::binary);
      f << "ply\nformat " << (binary ? "binary_little_endian" : "ascii")
        << " 1.0\ncomment graspxfer\nelement vertex 0\nproperty float x\nproperty float y\nproperty float "
           "z\nend_header\n";
      rc = f ? 0 : -1;
    } else {
      pcl::PLYWriter w;
      rc = w.write(path, c, origin, q, binary, false);
    }
  } catch (const std::exception& e) {
    fail(path, std::string("could not write: ") + e.what());
  }
  if (rc < 0) fail(path, "could not write the file");
}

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

void check_mesh(const Mesh& mesh, const char* name) {
  const Eigen::Index nv = mesh.vertices.rows();
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(i, k) < 0 || mesh.triangles(i, k) >= nv)
        throw std::invalid_argument(std::string(name) + ": triangle " + std::to_string(i) + " refers to vertex " +
                                    std::to_string(mesh.triangles(i, k)) + " of " + std::to_string(nv));
  check_cloud(mesh.vertices, name, 0);
}

// Uniform double in [0, 1) with 53 random bits, the same on every standard library.
double uniform01(std::mt19937& rng) {
  const std::uint64_t a = rng() >> 5, b = rng() >> 6;
  return (static_cast<double>(a) * 67108864.0 + static_cast<double>(b)) * (1.0 / 9007199254740992.0);
}

}  // namespace

// ------------------------------------------------------------------ public API

CloudData read_cloud_data(const std::string& path, bool keep_invalid, const std::string& label_field) {
  quiet_pcl();
  const std::string ext = extension(path);
  if (ext != ".pcd" && ext != ".ply") fail(path, "unknown extension '" + ext + "' (expected .pcd or .ply)");
  const std::string s = read_all(path);
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin = Eigen::Vector4f::Zero();
  Eigen::Quaternionf orientation = Eigen::Quaternionf::Identity();
  int version = 0, rc = 0;
  if (ext == ".pcd") {
    const PcdHeader h = check_pcd(path, s);
    if (h.points == 0) {
      CloudData d;
      d.width = static_cast<int>(h.width);
      d.height = static_cast<int>(h.height);
      return d;
    }
    try {
      pcl::PCDReader r;
      rc = r.read(path, blob, origin, orientation, version);
    } catch (const std::exception& e) {
      fail(path, std::string("PCL could not read the body: ") + e.what());
    }
  } else {
    const PlyHeader h = check_ply(path, s);
    const PlyElement* v = h.find("vertex");
    if (!v) fail(path, "PLY file has no vertex element");
    for (const char* a : {"x", "y", "z"}) {
      const PlyProperty* p = v->find(a);
      if (!p || p->list) fail(path, std::string("PLY vertex element has no scalar '") + a + "' property");
    }
    if (v->count == 0) return CloudData{};
    try {
      pcl::PLYReader r;
      rc = r.read(path, blob, origin, orientation, version);
    } catch (const std::exception& e) {
      fail(path, std::string("PCL could not read the body: ") + e.what());
    }
    origin.setZero();
    orientation.setIdentity();
  }
  if (rc < 0) fail(path, "PCL could not parse the body (corrupt data)");
  CloudData d = from_blob(path, blob, keep_invalid, label_field);
  if (origin.allFinite() && orientation.coeffs().allFinite() && orientation.norm() > 0.5) {
    d.sensor_pose.linear() = orientation.normalized().toRotationMatrix().cast<double>();
    d.sensor_pose.translation() = origin.head<3>().cast<double>();
  }
  return d;
}

Cloud read_cloud(const std::string& path) { return read_cloud_data(path, false, "").points; }

void write_cloud_data(const std::string& path, const CloudData& data, bool binary, bool compressed) {
  write_blob(path, to_blob(data), data.sensor_pose, binary, compressed);
}

void write_cloud(const std::string& path, const CloudRef& points, const Cloud* normals, bool binary, bool compressed) {
  CloudData d;
  d.points = points;
  if (normals) {
    if (normals->rows() != points.rows())
      throw std::invalid_argument("normals: expected " + std::to_string(points.rows()) + " rows, got " +
                                  std::to_string(normals->rows()));
    d.normals = *normals;
  }
  d.width = static_cast<int>(points.rows());
  write_cloud_data(path, d, binary, compressed);
}

Mesh read_mesh(const std::string& path, double scale) {
  quiet_pcl();
  if (!(scale > 0.0) || !std::isfinite(scale))
    throw std::invalid_argument("scale: must be positive and finite, got " + std::to_string(scale));
  const std::string ext = extension(path);
  if (ext != ".ply" && ext != ".obj") fail(path, "unknown mesh extension '" + ext + "' (expected .ply or .obj)");
  const std::string s = read_all(path);
  Mesh m;
  if (ext == ".obj") {
    m = read_obj(path, s);
  } else {
    const PlyHeader h = check_ply(path, s);
    const PlyElement* v = h.find("vertex");
    if (!v || v->count == 0) fail(path, "PLY mesh has no vertices");
    for (const char* a : {"x", "y", "z"}) {
      const PlyProperty* p = v->find(a);
      if (!p || p->list) fail(path, std::string("PLY vertex element has no scalar '") + a + "' property");
    }
    if (const PlyElement* f = h.find("face")) {
      const PlyProperty* idx = f->find("vertex_indices");
      if (!idx) idx = f->find("vertex_index");
      if (!idx || !idx->list || idx->is_float) fail(path, "PLY face element has no integer vertex_indices list");
    }
    pcl::PolygonMesh pm;
    int rc = -1;
    try {
      pcl::PLYReader r;
      rc = r.read(path, pm);
    } catch (const std::exception& e) {
      fail(path, std::string("PCL could not read the body: ") + e.what());
    }
    if (rc < 0) fail(path, "PCL could not parse the body (corrupt data)");
    m.vertices = from_blob(path, pm.cloud, true, "").points;
    std::size_t nt = 0;
    for (const auto& p : pm.polygons) {
      if (p.vertices.size() < 3) fail(path, "a face has fewer than 3 vertices");
      nt += p.vertices.size() - 2;
    }
    m.triangles.resize(static_cast<Eigen::Index>(nt), 3);
    Eigen::Index r = 0;
    for (std::size_t k = 0; k < pm.polygons.size(); ++k) {
      const auto& p = pm.polygons[k].vertices;
      for (const auto i : p)
        if (i < 0 || static_cast<std::size_t>(i) >= static_cast<std::size_t>(m.vertices.rows()))
          fail(path, "face " + std::to_string(k) + " refers to vertex " + std::to_string(i) + " of " +
                         std::to_string(m.vertices.rows()));
      for (std::size_t j = 1; j + 1 < p.size(); ++j, ++r)
        m.triangles.row(r) << static_cast<int>(p[0]), static_cast<int>(p[j]), static_cast<int>(p[j + 1]);
    }
  }
  if (!m.vertices.allFinite()) fail(path, "mesh has non-finite vertex coordinates");
  m.vertices *= scale;
  return m;
}

void write_mesh(const std::string& path, const Mesh& mesh, bool binary) {
  quiet_pcl();
  check_mesh(mesh, "mesh");
  const std::string ext = extension(path);
  if (ext != ".ply" && ext != ".obj") fail(path, "unknown mesh extension '" + ext + "' (expected .ply or .obj)");
  check_writable(path);
  if (ext == ".obj") {
    std::ofstream f(path);
    if (!f) fail(path, "cannot open for writing");
    f.precision(17);
    f << "# written by graspxfer\n";
    for (Eigen::Index i = 0; i < mesh.vertices.rows(); ++i)
      f << "v " << mesh.vertices(i, 0) << ' ' << mesh.vertices(i, 1) << ' ' << mesh.vertices(i, 2) << '\n';
    for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i)
      f << "f " << mesh.triangles(i, 0) + 1 << ' ' << mesh.triangles(i, 1) + 1 << ' ' << mesh.triangles(i, 2) + 1
        << '\n';
    if (!f) fail(path, "write error");
    return;
  }
  CloudData d;
  d.points = mesh.vertices;
  pcl::PolygonMesh pm;
  pm.cloud = to_blob(d);
  pm.polygons.resize(static_cast<std::size_t>(mesh.triangles.rows()));
  for (Eigen::Index i = 0; i < mesh.triangles.rows(); ++i)
    pm.polygons[static_cast<std::size_t>(i)].vertices = {static_cast<pcl::index_t>(mesh.triangles(i, 0)),
                                                         static_cast<pcl::index_t>(mesh.triangles(i, 1)),
                                                         static_cast<pcl::index_t>(mesh.triangles(i, 2))};
  int rc = -1;
  try {
    rc = binary ? pcl::io::savePLYFileBinary(path, pm) : pcl::io::savePLYFile(path, pm, 9);
  } catch (const std::exception& e) {
    fail(path, std::string("could not write: ") + e.what());
  }
  if (rc < 0) fail(path, "could not write the file");
}

Cloud sample_surface(const Mesh& mesh, int n, std::uint32_t seed, Cloud* normals) {
  if (n < 0) throw std::invalid_argument("n: must be non-negative, got " + std::to_string(n));
  check_mesh(mesh, "mesh");
  const Eigen::Index nt = mesh.triangles.rows();
  std::vector<double> cumulative(static_cast<std::size_t>(nt));
  Cloud face_normal(nt, 3);
  double total = 0.0;
  for (Eigen::Index i = 0; i < nt; ++i) {
    const Eigen::Vector3d a = mesh.vertices.row(mesh.triangles(i, 0)), b = mesh.vertices.row(mesh.triangles(i, 1)),
                          c = mesh.vertices.row(mesh.triangles(i, 2));
    const Eigen::Vector3d cr = (b - a).cross(c - a);
    const double area = 0.5 * cr.norm();
    total += area;
    cumulative[static_cast<std::size_t>(i)] = total;
    face_normal.row(i) = area > 0 ? Eigen::RowVector3d((cr / (2.0 * area)).transpose()) : Eigen::RowVector3d::Zero();
  }
  if (!(total > 0.0)) throw std::invalid_argument("mesh: has no triangle of positive area to sample");
  std::mt19937 rng(seed);
  Cloud out(n, 3);
  if (normals) normals->resize(n, 3);
  for (int k = 0; k < n; ++k) {
    const double pick = uniform01(rng) * total;
    auto it = std::upper_bound(cumulative.begin(), cumulative.end(), pick);
    if (it == cumulative.end()) --it;
    const Eigen::Index i = it - cumulative.begin();
    const double r1 = std::sqrt(uniform01(rng)), r2 = uniform01(rng);
    const Eigen::RowVector3d a = mesh.vertices.row(mesh.triangles(i, 0)), b = mesh.vertices.row(mesh.triangles(i, 1)),
                             c = mesh.vertices.row(mesh.triangles(i, 2));
    out.row(k) = (1.0 - r1) * a + r1 * (1.0 - r2) * b + r1 * r2 * c;
    if (normals) normals->row(k) = face_normal.row(i);
  }
  return out;
}

}  // namespace io
}  // namespace graspxfer
