#pragma once
// Deprecated location: the depth-image functions (io::cloud_from_depth, io::read_intrinsics) are
// in the core layer; include <graspxfer/core/depth.hpp>. This header only forwards there and will
// be removed in a later minor release.
#include <graspxfer/core/depth.hpp>
