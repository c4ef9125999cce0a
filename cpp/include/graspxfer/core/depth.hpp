#pragma once
/// Depth images to organised point clouds (pinhole back-projection).
///
/// A depth camera (RealSense, Kinect, Zivid, a stereo head) delivers an image of distances along
/// the optical axis. cloud_from_depth turns one into the organised cloud the rest of graspxfer
/// takes (io::CloudData, width x height rows, row-major pixels), in the camera frame of OpenCV and
/// ROS optical frames: x right, y down, z forward (along the optical axis), metres.

#include <graspxfer/core/io.hpp>

#include <Eigen/Core>

#include <cstdint>

namespace graspxfer {
namespace io {

/// Depth values, one per pixel, row-major (rows = image height, cols = image width), in the
/// sensor's units (metres for float images, usually millimetres for 16-bit images).
using DepthImage = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Largest image cloud_from_depth takes (width x height), 2^26 = 67 megapixels: a bigger one is
/// almost certainly a wrong shape, and its cloud would need more than 1.5 GB.
constexpr std::int64_t kMaxDepthPixels = std::int64_t{1} << 26;

/// The organised cloud of a depth image: for the pixel in row v and column u (pixel centres at
/// integer coordinates, OpenCV's convention) with depth d * depth_scale = z > 0, the point
/// z * K^-1 (u, v, 1). Pixels whose depth is 0, negative, NaN or infinite (the usual "no return"
/// codes) give a NaN row, so the cloud stays width x height (`width` = image columns, `height` =
/// image rows, `indices` = 0..N-1).
///
/// - K: the 3x3 camera matrix [fx s cx; 0 fy cy; 0 0 1]; fx, fy > 0 and finite, the skew s and
///   the principal point finite, the last row (0, 0, 1) and K(1, 0) = 0.
/// - depth_scale: metres per depth unit, finite and > 0 (0.001 for millimetre images).
/// - rgb: optional colours, one row per pixel (row-major, H * W rows), aligned to the depth image;
///   they become the cloud's `colors`.
///
/// Throws std::invalid_argument naming the argument and value when any of these does not hold,
/// when the image is empty or larger than kMaxDepthPixels, or when rgb's row count is not H * W.
CloudData cloud_from_depth(const DepthImage& depth, const Eigen::Matrix3d& K, double depth_scale = 1.0,
                           const Colors* rgb = nullptr);

/// Checks a camera matrix as cloud_from_depth does (throws std::invalid_argument naming `name`).
void check_intrinsics(const Eigen::Matrix3d& K, const char* name = "K");

/// A camera's intrinsics as read from a calibration file.
struct Intrinsics {
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();  ///< [[fx, s, cx], [0, fy, cy], [0, 0, 1]], pixels
  int width = 0;                                    ///< image width in pixels, 0 when the file does not say
  int height = 0;                                   ///< image height in pixels, 0 when the file does not say
  double depth_scale = 0.0;                         ///< metres per depth unit, 0 when the file does not say
};

/// Reads camera intrinsics from a .json or .yaml/.yml file. Accepted layouts (at the top level, or
/// under a key "intrinsics", "camera" or "depth"):
/// - fx, fy, cx, cy (and optionally skew): numbers in pixels;
/// - K, camera_matrix or intrinsics_matrix: a 3x3 nested list, 9 numbers row-major, or
///   {rows: 3, cols: 3, data: [9 numbers]} (OpenCV / ROS camera_info YAML);
/// - optional width / height (or image_width / image_height) and depth_scale (metres per unit).
/// Throws graspxfer::IOError("<path>: ...") naming the key for a missing, unreadable or malformed
/// file, and for a K that check_intrinsics rejects.
Intrinsics read_intrinsics(const std::string& path);

}  // namespace io
}  // namespace graspxfer
