#pragma once
// Fixed-size Eigen types for the fixed-size objects of the paper (2 joints, 6 muscles).
#include <Eigen/Core>

namespace mskstab {

using Vec2 = Eigen::Vector2d;
using Vec4 = Eigen::Vector4d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat2 = Eigen::Matrix2d;
// W: muscle space -> joint space (6). Row-major: the hot path works on its two rows as 6-vectors.
using Mat26 = Eigen::Matrix<double, 2, 6, Eigen::RowMajor>;
using Mat62 = Eigen::Matrix<double, 6, 2>;  // W+, Jhat
using Mat6 = Eigen::Matrix<double, 6, 6>;

// A closed interval [min, max] of a configured axis or of a design variable's bounds (a key
// *_range in every section).
struct Range {
  double min = 0, max = 0;
  bool operator==(const Range&) const = default;
};

}  // namespace mskstab
