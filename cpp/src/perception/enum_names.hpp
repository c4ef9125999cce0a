#pragma once
// Private: the name tables of the perception layer's enums (core/detail/enum_names.hpp).
#include <graspxfer/perception/perception.hpp>

#include "core/detail/enum_names.hpp"

namespace graspxfer::enums {

template <>
struct Names<perception::Frame> {
  static constexpr Name<perception::Frame> values[] = {
      {perception::Frame::Camera, "camera", nullptr},
      {perception::Frame::Base, "base", nullptr},
  };
};

template <>
struct Names<perception::ClusterMethod> {
  static constexpr Name<perception::ClusterMethod> values[] = {
      {perception::ClusterMethod::Dbscan, "dbscan", "Density clusters cut at sharp concave creases (crease_angle)."},
      {perception::ClusterMethod::Lccp, "lccp",
       "Supervoxels joined across convex connections (LCCP), container insides joined to their outsides."},
  };
};

template <>
struct Names<perception::SegmentationStatus> {
  static constexpr Name<perception::SegmentationStatus> values[] = {
      {perception::SegmentationStatus::Ok, "ok", nullptr},
      {perception::SegmentationStatus::NoPoints, "no_points", nullptr},
      {perception::SegmentationStatus::NoObjects, "no_objects", nullptr},
  };
};

}  // namespace graspxfer::enums
