#include "core/io/io_detail.hpp"

#include <set>

namespace graspxfer {
namespace io {
namespace detail {

namespace {

// The header lines up to DATA, each checked, and the keys every file needs.
PcdHeader read_pcd_header(const std::string& path, const std::string& s) {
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
  return h;
}

// The fields agree with each other and with the sizes; fills point_size and values_per_point.
void check_pcd_fields(const std::string& path, PcdHeader& h) {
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
}

// A binary body: exactly POINTS x the point size (PCL's page of zero padding tolerated).
void check_pcd_binary(const std::string& path, const std::string& s, const PcdHeader& h, std::uint64_t available,
                      std::uint64_t needed) {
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
}

// A binary_compressed body: size words that agree with the header and the file.
void check_pcd_compressed(const std::string& path, const std::string& s, const PcdHeader& h, std::uint64_t available,
                          std::uint64_t needed) {
  if (h.points == 0) return;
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
}

// An ascii body: one line per point, each with one number per value.
void check_pcd_ascii(const std::string& path, const std::string& s, const PcdHeader& h) {
  std::string_view line;
  Lines body(s, h.data_offset);
  std::uint64_t n = 0;
  while (body.next(line)) {
    const auto t = tokens(line);
    if (t.empty()) continue;
    if (n == h.points) fail(path, "ascii body has more data lines than POINTS " + std::to_string(h.points));
    if (t.size() != h.values_per_point)
      fail(path, "ascii point " + std::to_string(n) + " has " + std::to_string(t.size()) + " values, the header says " +
                     std::to_string(h.values_per_point));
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

}  // namespace

PcdHeader check_pcd(const std::string& path, const std::string& s) {
  PcdHeader h = read_pcd_header(path, s);
  check_pcd_fields(path, h);
  const std::uint64_t available = s.size() - std::min(s.size(), h.data_offset);
  const std::uint64_t needed = h.points * h.point_size;
  if (h.data == "binary")
    check_pcd_binary(path, s, h, available, needed);
  else if (h.data == "binary_compressed")
    check_pcd_compressed(path, s, h, available, needed);
  else
    check_pcd_ascii(path, s, h);
  return h;
}

}  // namespace detail
}  // namespace io
}  // namespace graspxfer
