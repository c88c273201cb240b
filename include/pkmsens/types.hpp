#pragma once
// The matrix and vector aliases of pkmsens (double precision, fixed sizes where the size is
// fixed by the model). Every header and source of the library uses these names.
#include <Eigen/Core>

namespace pkmsens {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Vec11 = Eigen::Matrix<double, 11, 1>;
using Vec60 = Eigen::Matrix<double, 60, 1>;
using VecX = Eigen::VectorXd;

using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat3x18 = Eigen::Matrix<double, 3, 18>;
using Mat3x21 = Eigen::Matrix<double, 3, 21>;
using Mat3x33 = Eigen::Matrix<double, 3, 33>;
using Mat3x60 = Eigen::Matrix<double, 3, 60>;
using Mat6x60 = Eigen::Matrix<double, 6, 60>;
using Mat18x60 = Eigen::Matrix<double, 18, 60>;
using Mat33x60 = Eigen::Matrix<double, 33, 60>;
using Mat3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;
// 6 x n: a linear map to (dp, dtheta), or n samples of (dp mm, dtheta rad) as columns.
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using MatX = Eigen::MatrixXd;
// A batch of N poses as the rows of an N x 3 matrix (a column-major Eigen matrix is taken as it
// is; any other layout, e.g. a row-major buffer, is copied once by Eigen::Ref).
using PoseRows = Eigen::Matrix<double, Eigen::Dynamic, 3>;
using PoseBatch = Eigen::Ref<const PoseRows>;

}  // namespace pkmsens
