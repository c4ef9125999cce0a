#include "core/io/io_detail.hpp"

#include <set>

namespace graspxfer {
namespace io {
namespace detail {

namespace {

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

// The header up to end_header, every line checked; `body` is set to where the body starts.
PlyHeader read_ply_header(const std::string& path, const std::string& s, std::size_t& body) {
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
  body = lines.pos();
  return h;
}

// Names unique, counts the body can hold, colour properties PCL can pack, an organisation that
// matches the vertex count.
void check_ply_elements(const std::string& path, const PlyHeader& h, std::uint64_t body_bytes) {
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
}

// An ascii body: every item of every element on its own line, numbers only, range_grid's vertex
// indices below `vertices`, nothing after the last element.
void check_ply_ascii_body(const std::string& path, const std::string& s, const PlyHeader& h, std::size_t body,
                          std::uint64_t vertices) {
  std::string_view line;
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
}

// A binary body: every list length within the file, range_grid's vertex indices below `vertices`,
// nothing after the last element but a newline.
void check_ply_binary_body(const std::string& path, const std::string& s, const PlyHeader& h, std::size_t body,
                           std::uint64_t vertices) {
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
          if (n > 1 || p.is_float)
            fail(path, "range_grid " + std::to_string(i) + ": expected at most one integer vertex index");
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

}  // namespace

PlyHeader check_ply(const std::string& path, const std::string& s) {
  std::size_t body = 0;
  const PlyHeader h = read_ply_header(path, s, body);
  check_ply_elements(path, h, s.size() - std::min<std::uint64_t>(s.size(), body));
  // PCL follows range_grid's vertex indices without checking them.
  const PlyElement* vertex_element = h.find("vertex");
  const std::uint64_t vertices = vertex_element ? vertex_element->count : 0;
  if (h.format == "ascii")
    check_ply_ascii_body(path, s, h, body, vertices);
  else
    check_ply_binary_body(path, s, h, body, vertices);
  return h;
}

}  // namespace detail
}  // namespace io
}  // namespace graspxfer
