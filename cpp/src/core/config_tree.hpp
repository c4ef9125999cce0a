#pragma once
// Private to the library: the one bounded reader of small structured files (config files, camera
// intrinsics), JSON or YAML by extension, as a JSON tree; and the YAML writer of such a tree.
// The limits keep parsing, converting and quoting a hostile file bounded in time, memory and
// stack: 16 MiB, 64 levels of nesting, 10^6 values (YAML aliases expanded), no duplicate keys,
// valid UTF-8. Errors are ConfigError("<path>: ...").
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>

namespace graspxfer {
namespace detail {

constexpr std::size_t kMaxConfigBytes = 16u << 20;

/// True for .yaml / .yml, false for .json; ConfigError for any other extension.
bool is_yaml_path(const std::string& path);

/// JSON text as a tree, under the limits; `source` names it in errors.
nlohmann::json parse_config_json(const std::string& text, const std::string& source);

/// A .json or .yaml/.yml file as a tree, under the limits. A null YAML document is an empty object.
nlohmann::json read_config_tree(const std::string& path);

/// The tree as YAML text (block mappings; lists of scalars in flow style; doubles to 17 digits).
std::string tree_to_yaml(const nlohmann::json& tree);

}  // namespace detail
}  // namespace graspxfer
