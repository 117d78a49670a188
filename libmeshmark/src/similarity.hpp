// A similarity transform and its least-squares fit (Umeyama), shared by the
// registration (detect.cpp) and the window placement by vertex order
// (locate.cpp). docs/method.md §5.
#pragma once

#include <vector>

#include <Eigen/Dense>

namespace meshmark {
namespace detail {

// x -> s R x + t
struct Similarity {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    double s = 1;
    Eigen::Vector3d apply(const Eigen::Vector3d& x) const { return s * (R * x) + t; }
};

// The similarity best mapping X[i] onto Y[i] for i in `use` (at least 3 points
// that are not collinear); false if none is defined.
bool fit_similarity(const std::vector<Eigen::Vector3d>& X, const std::vector<Eigen::Vector3d>& Y,
                    const std::vector<int>& use, Similarity& out);

}  // namespace detail
}  // namespace meshmark
