#pragma once
// Internal: the bounded JSON/YAML file reader behind PlannerConfig::load, for other readers of
// small structured files (camera intrinsics).
#include <nlohmann/json.hpp>

#include <string>

namespace graspxfer {
namespace detail {
/// A .json or .yaml/.yml file as a JSON tree, under the config-file limits (16 MiB, 64 levels,
/// 10^6 values, no duplicate keys). Throws ConfigError("<path>: ...").
nlohmann::json read_config_tree(const std::string& path);
}  // namespace detail
}  // namespace graspxfer
