// The model every free-form method shares (lattice, mvc, harmonic, wachspress, barycentric):
// each mesh vertex is a fixed combination of the control points,
//   x_i = sum_j W(i, j) c_j,
// with W computed once per session by the method (its coordinate type). A solve is then a
// product with the control points' positions, written as a displacement from rest,
//   X = P + W (C - C_rest),
// so an unchanged control structure gives the mesh back bit for bit (not merely to the
// coordinates' linear precision), and only the columns of control points that moved are read:
// the frame costs #V x 3 multiply-adds per moved point, parallel over blocks of rows, with no
// allocation. When fewer points changed since the previous solve of the same state than have
// moved from rest, the state's previous result is updated by the changed columns alone.
//
// No factorization: any constraint set (none, some or all of the control points) is valid, and
// control points in no constraint stay at rest. Direct: one pass, StopReason::Direct, energy 0.
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>

#include "common/status.h"
#include "deform/deformer.h"

namespace deform {

/// Coordinates of points with respect to control points, as computed by a method.
struct Coordinates {
  /// #points x #controls, column-major (one contiguous column per control point).
  Eigen::MatrixXd W;
  /// What the precomputation measured (Model::precompute_figures()), e.g. the discretization's
  /// linear precision error as a fraction of the bounding-box diagonal.
  std::map<std::string, double> figures;
};

/// The largest weight matrix a model may hold, in entries (8 bytes each): 2^31 (16 GiB).
constexpr double kMaxCoordinateEntries = 2147483648.0;

/// Linear precision and partition of unity of W as measured on `points` against the control
/// points' rest positions: max_i |sum_j W(i,j) c_j - p_i| / diagonal and max_i |sum_j W(i,j) - 1|.
struct CoordinateErrors {
  double linear_precision = 0;  ///< fraction of `diagonal`
  double partition_of_unity = 0;
};
CoordinateErrors coordinate_errors(const Eigen::MatrixXd& W, const Eigen::MatrixX3d& points,
                                   const Eigen::MatrixX3d& control_rest, double diagonal);

/// Builds the model. `rest` is the mesh's vertices (#V x 3), `control_rest` the control points
/// (#controls x 3), `coordinates.W` #V x #controls. The figures get `weights_bytes` added, and
/// `linear_precision_error` and `partition_of_unity_error` (coordinate_errors on the mesh, a
/// fraction of its bounding-box diagonal) when the method did not measure them.
/// Errors: InvalidArgument for shapes that do not match or non-finite weights (naming the
/// vertex).
Result<std::unique_ptr<Model>> make_coordinates_model(std::string method, ControlKind kind,
                                                      const Eigen::MatrixX3d& rest,
                                                      Eigen::MatrixX3d control_rest,
                                                      Coordinates coordinates);

}  // namespace deform
