#pragma once
/// Canonical form (Elad & Kimmel, "On bending invariant signatures for surfaces", TPAMI 2003): a
/// cloud redrawn so that Euclidean distances between its points equal the geodesic distances
/// along its surface. Bending a cable, opening pliers or turning a joint keeps geodesic distances,
/// so two poses of one object have (nearly) the same canonical form, up to a rigid motion and a
/// reflection, while a wrench and a cable of the same outline do not.
///
/// Geodesic distances are shortest paths in the graph joining every point to its `neighbours`
/// nearest points, made one connected piece by adding the edges of the Euclidean minimum spanning
/// tree (so a gap in a scan costs its Euclidean width instead of splitting the graph). The form is
/// the classical multidimensional scaling (MDS) of those distances into 3-D: the top three
/// eigenvectors of the doubly centred matrix -1/2 J D^2 J, scaled by the square roots of their
/// eigenvalues.
///
/// recognize() registers the canonical form of each template to that of the object (rigid CPD with
/// scale) and ranks templates by the better of this intrinsic residual and the extrinsic one of
/// the warp (RecognitionOptions::intrinsic_weight).

#include <graspxfer/core/types.hpp>

#include <Eigen/Core>

namespace graspxfer {

/// Geodesic distances (metres, M x M, symmetric, zero diagonal) between the rows of `points`
/// (M x 3, at least 2 finite points) along the `neighbours`-nearest-neighbour graph joined into
/// one piece by the Euclidean minimum spanning tree (see the file comment). O(M^2) memory.
Eigen::MatrixXd geodesic_distances(const CloudRef& points, int neighbours = 8);

/// The canonical form of `cloud` (N x 3, metres, at least 10 finite points): its farthest-point
/// subsample of min(N, points) points (points >= 10), mapped to 3-D by classical MDS of their
/// geodesic distances. Row i is the image of the i-th subsample point; the result is centred
/// at the origin and its axes are the MDS axes, largest spread first. Each axis's sign is fixed
/// (its largest coordinate is positive), so the result is deterministic; a reflection of another
/// pose's form remains possible. O(points^2) memory, O(points^3) time.
Cloud canonical_form(const CloudRef& cloud, int points = 300, int neighbours = 8);

}  // namespace graspxfer
