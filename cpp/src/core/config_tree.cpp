// The bounded reader and writer of small structured files (core/config_tree.hpp).
#include "core/config_tree.hpp"

#include <yaml-cpp/yaml.h>
#include <graspxfer/core/types.hpp>

#include "core/json_text.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

namespace graspxfer {
namespace detail {
namespace {

using nlohmann::json;

[[noreturn]] void config_error(const std::string& where, const std::string& what) {
  throw ConfigError(where + ": " + what);
}

// Limits on what a config file may hold: nobody writes a config this deep or this large, and the
// limits keep parsing, converting and quoting a hostile file bounded in time, memory and stack.
constexpr int kMaxDepth = 64;
constexpr std::size_t kMaxNodes = 1000000;

bool valid_utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    const std::size_t n = c < 0x80                   ? 0
                          : (c >= 0xc2 && c <= 0xdf) ? 1
                          : (c >> 4) == 0xe          ? 2
                          : (c >= 0xf0 && c <= 0xf4) ? 3
                                                     : 9;
    if (n == 9 || s.size() - i <= n) return false;
    for (std::size_t k = 1; k <= n; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 2) return false;
    i += n + 1;
  }
  return true;
}

// Depth and node count are bounded: an alias cycle (a: &a {b: *a}) would otherwise recurse
// forever and a "billion laughs" of nested aliases expand without limit.
struct YamlConverter {
  const std::string& source;
  std::size_t nodes = 0;
  json operator()(const YAML::Node& n, int depth) {
    if (depth > kMaxDepth)
      config_error(source, "YAML nested deeper than " + std::to_string(kMaxDepth) + " levels (or an alias cycle)");
    if (++nodes > kMaxNodes)
      config_error(source, "YAML expands to more than " + std::to_string(kMaxNodes) + " values (aliases?)");
    switch (n.Type()) {
      case YAML::NodeType::Null:
      case YAML::NodeType::Undefined:
        return nullptr;
      case YAML::NodeType::Sequence: {
        json a = json::array();
        for (std::size_t i = 0; i < n.size(); ++i) a.push_back((*this)(n[i], depth + 1));
        return a;
      }
      case YAML::NodeType::Map: {
        json o = json::object();
        for (const auto& kv : n) {
          if (!kv.first.IsScalar()) config_error(source, "YAML keys must be plain strings (complex key found)");
          const std::string key = kv.first.Scalar();
          if (!valid_utf8(key)) config_error(source, "YAML key is not valid UTF-8");
          if (o.contains(key)) config_error(source, "duplicate key '" + key + "'");
          o[key] = (*this)(kv.second, depth + 1);
        }
        return o;
      }
      case YAML::NodeType::Scalar: {
        const std::string s = n.Scalar();
        if (!valid_utf8(s)) config_error(source, "YAML string is not valid UTF-8");
        if (n.Tag() == "!") return s;  // quoted
        if (s == "true" || s == "True") return true;
        if (s == "false" || s == "False") return false;
        if (s == "null" || s == "~") return nullptr;
        // integers stay integers (out of range: an error, not a wrapped value), other numbers are
        // doubles, everything else a string
        if (s.empty()) return s;
        char* end = nullptr;
        errno = 0;
        const long long i = std::strtoll(s.c_str(), &end, 10);
        if (end && *end == '\0') {
          if (errno != ERANGE) return i;
          errno = 0;
          const unsigned long long u = std::strtoull(s.c_str(), &end, 10);
          if (s[0] != '-' && errno != ERANGE) return static_cast<std::uint64_t>(u);
          config_error(source, "integer " + s.substr(0, 40) + " is out of range");
        }
        const double d = std::strtod(s.c_str(), &end);
        if (end && *end == '\0') return d;
        return s;
      }
    }
    return nullptr;
  }
};

json yaml_to_json(const YAML::Node& n, const std::string& source) {
  YamlConverter convert{source};
  return convert(n, 0);
}

// Parses JSON text: bounded in size and depth, duplicate keys are errors (core/json_text.hpp).
}  // namespace

json parse_config_json(const std::string& text, const std::string& source) {
  if (text.size() > kMaxConfigBytes) config_error(source, "config file is larger than 16 MiB");
  return parse_json_text<ConfigError>(text, source, kMaxDepth);
}

namespace {

void emit(YAML::Emitter& e, const json& j) {
  if (j.is_object()) {
    e << YAML::BeginMap;
    for (const auto& item : j.items()) {
      e << YAML::Key << item.key() << YAML::Value;
      emit(e, item.value());
    }
    e << YAML::EndMap;
  } else if (j.is_array()) {
    const bool flat = std::all_of(j.begin(), j.end(), [](const json& x) { return x.is_primitive(); });
    e << (flat ? YAML::Flow : YAML::Block) << YAML::BeginSeq;
    for (const auto& x : j) emit(e, x);
    e << YAML::EndSeq;
  } else if (j.is_null()) {
    e << YAML::Null;
  } else if (j.is_boolean()) {
    e << j.get<bool>();
  } else if (j.is_number_integer()) {
    e << j.get<long long>();
  } else if (j.is_number()) {
    e << YAML::Precision(17) << j.get<double>();
  } else {
    e << j.get<std::string>();
  }
}

// yaml-cpp parses flow collections recursively: bound their nesting before it sees the text.
void check_yaml_nesting(const std::string& text, const std::string& source) {
  int depth = 0;
  char quote = 0;
  bool comment = false;
  for (char ch : text) {
    if (comment) {
      comment = ch != '\n';
      continue;
    }
    if (quote) {
      if (ch == quote || ch == '\n') quote = 0;
      continue;
    }
    if (ch == '#')
      comment = true;
    else if (ch == '"' || ch == '\'')
      quote = ch;
    else if (ch == '[' || ch == '{') {
      if (++depth > kMaxDepth) config_error(source, "YAML nested deeper than " + std::to_string(kMaxDepth) + " levels");
    } else if ((ch == ']' || ch == '}') && depth > 0) {
      --depth;
    }
  }
}

}  // namespace

bool is_yaml_path(const std::string& path) {
  auto ends = [&](const char* s) {
    const std::string x(s);
    return path.size() >= x.size() && path.compare(path.size() - x.size(), x.size(), x) == 0;
  };
  if (ends(".yaml") || ends(".yml")) return true;
  if (ends(".json")) return false;
  throw ConfigError(path + ": unknown config format (use .json, .yaml or .yml)");
}

// A JSON or YAML file (by extension) as a JSON tree, with the limits of config files (size, nesting,
// alias expansion, duplicate keys, UTF-8). A null YAML document is an empty object. ConfigError("<path>: ...").
nlohmann::json read_config_tree(const std::string& path) {
  const bool yaml = is_yaml_path(path);
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw ConfigError(path + ": no such config file");
  if (!S_ISREG(st.st_mode)) throw ConfigError(path + ": not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open the config file");
  std::string text;
  char chunk[65536];
  while (in.read(chunk, sizeof chunk) || in.gcount() > 0) {
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxConfigBytes) throw ConfigError(path + ": config file is larger than 16 MiB");
  }
  if (in.bad()) throw ConfigError(path + ": cannot read the config file");
  if (!yaml) return parse_config_json(text, path);
  check_yaml_nesting(text, path);
  try {
    const YAML::Node root = YAML::Load(text);
    if (root.IsNull()) return json::object();
    return yaml_to_json(root, path);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": not valid YAML (" + e.what() + ")");
  }
}

std::string tree_to_yaml(const json& tree) {
  YAML::Emitter e;
  emit(e, tree);
  return e.c_str();
}

}  // namespace detail
}  // namespace graspxfer
