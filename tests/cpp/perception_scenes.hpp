#pragma once
// Synthetic perception scenes shared by test_perception.cpp and test_segment.cpp.
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <graspxfer/perception/perception.hpp>
#include <numeric>
#include <random>
#include <set>

namespace perception_scenes {

using namespace graspxfer;
using namespace graspxfer::perception;

const double kNaN = std::numeric_limits<double>::quiet_NaN();

inline Cloud rows_of(const std::vector<Eigen::Vector3d>& pts) {
  Cloud c(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) c.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  return c;
}

inline std::vector<int> range(int a, int b) {
  std::vector<int> v(static_cast<std::size_t>(b - a));
  std::iota(v.begin(), v.end(), a);
  return v;
}

// A 3 x 3 grid of spacing 0.01 in the plane z = 0, lower-left corner at (x0, y0).
inline void grid3(std::vector<Eigen::Vector3d>& pts, double x0, double y0) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) pts.emplace_back(x0 + 0.01 * i, y0 + 0.01 * j, 0.0);
}

// Points on a grid of spacing h over the rectangle [x0, x1] x [y0, y1] at height z.
inline void patch(std::vector<Eigen::Vector3d>& pts, double x0, double x1, double y0, double y1, double z, double h) {
  for (double x = x0; x <= x1 + 1e-9; x += h)
    for (double y = y0; y <= y1 + 1e-9; y += h) pts.emplace_back(x, y, z);
}

// A floor (z = 0, x in [0, 0.2]) and a wall (x = 0, up to 15 cm) meeting in a concave seam at x = 0,
// like two objects touching; 5 mm grids, y in [-0.1, 0.1].
inline std::vector<Eigen::Vector3d> floor_and_wall() {
  std::vector<Eigen::Vector3d> pts;
  patch(pts, 0.0, 0.2, -0.1, 0.1, 0.0, 0.005);
  for (double z = 0.005; z <= 0.15 + 1e-9; z += 0.005)
    for (double y = -0.1; y <= 0.1 + 1e-9; y += 0.005) pts.emplace_back(0.0, y, z);
  return pts;
}

// Uniform points on a sphere (Fibonacci lattice).
inline void sphere(std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& c, double r, int n) {
  for (int k = 0; k < n; ++k) {
    const double z = 1.0 - 2.0 * (k + 0.5) / n, a = k * M_PI * (3.0 - std::sqrt(5.0));
    const double s = std::sqrt(1.0 - z * z);
    pts.push_back(c + r * Eigen::Vector3d(s * std::cos(a), s * std::sin(a), z));
  }
}

// Surface of an axis-aligned box, sampled on a grid of spacing h.
inline void box(std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double h) {
  for (double x = lo.x(); x <= hi.x() + 1e-9; x += h)
    for (double y = lo.y(); y <= hi.y() + 1e-9; y += h)
      for (double z = lo.z(); z <= hi.z() + 1e-9; z += h) {
        const bool face = std::abs(x - lo.x()) < 1e-9 || std::abs(x - hi.x()) < 1e-9 || std::abs(y - lo.y()) < 1e-9 ||
                          std::abs(y - hi.y()) < 1e-9 || std::abs(z - lo.z()) < 1e-9 || std::abs(z - hi.z()) < 1e-9;
        if (face) pts.emplace_back(x, y, z);
      }
}

// Keeps the points whose outward normal faces `eye`: what a sensor there sees of a closed surface.
template <typename NormalOf>
inline void visible_from(std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& eye, NormalOf normal_of) {
  pts.erase(
      std::remove_if(pts.begin(), pts.end(), [&](const Eigen::Vector3d& p) { return normal_of(p).dot(eye - p) <= 0; }),
      pts.end());
}

inline int finite_rows(const Cloud& c) {
  int n = 0;
  for (Eigen::Index i = 0; i < c.rows(); ++i) n += c.row(i).allFinite();
  return n;
}

// A tabletop in a camera-like frame: table z = 0 (normal +z), sensor above at (0, 0, 1).
struct Synthetic {
  Cloud points;
  std::vector<int> label;  // -1 table, -2 noise / NaN, k >= 0 object k
};

inline Synthetic tabletop(bool with_objects = true, std::uint32_t seed = 1) {
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> label;
  const auto add = [&](std::vector<Eigen::Vector3d>&& p, int l) {
    for (auto& x : p) {
      pts.push_back(x);
      label.push_back(l);
    }
  };
  std::vector<Eigen::Vector3d> t;
  patch(t, -0.3, 0.3, -0.3, 0.3, 0.0, 0.004);
  add(std::move(t), -1);
  if (with_objects) {
    // Objects float 3 cm above the table so that every voxel belongs to exactly one thing.
    const Eigen::Vector3d eye(0.0, 0.0, 1.0), ca(-0.15, -0.1, 0.07), cc(0.12, -0.15, 0.05);
    const Eigen::Vector3d lo(0.05, 0.05, 0.03), hi(0.15, 0.12, 0.09);
    std::vector<Eigen::Vector3d> a, b, c;
    sphere(a, ca, 0.04, 6000);
    visible_from(a, eye, [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(p - ca); });
    box(b, lo, hi, 0.004);
    visible_from(b, eye, [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d q = (p - 0.5 * (lo + hi)).cwiseQuotient(0.5 * (hi - lo));
      Eigen::Index k;
      q.cwiseAbs().maxCoeff(&k);
      return Eigen::Vector3d(Eigen::Vector3d::Unit(k) * q[k]);
    });
    sphere(c, cc, 0.02, 1600);
    visible_from(c, eye, [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(p - cc); });
    add(std::move(a), 0);
    add(std::move(b), 1);
    add(std::move(c), 2);
  }
  // Interleave invalid rows, as an organised scan has.
  std::vector<Eigen::Vector3d> out;
  std::vector<int> out_label;
  std::mt19937 rng(seed);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (rng() % 10 == 0) {
      out.emplace_back(kNaN, kNaN, kNaN);
      out_label.push_back(-2);
    }
    out.push_back(pts[i]);
    out_label.push_back(label[i]);
  }
  // A few isolated points in the air: noise for DBSCAN.
  for (int k = 0; k < 5; ++k) {
    out.emplace_back(-0.25 + 0.1 * k, 0.25, 0.3);
    out_label.push_back(-2);
  }
  return {rows_of(out), out_label};
}

inline std::vector<int> rows_with(const std::vector<int>& label, int l) {
  std::vector<int> r;
  for (std::size_t i = 0; i < label.size(); ++i)
    if (label[i] == l) r.push_back(static_cast<int>(i));
  return r;
}

}  // namespace perception_scenes
