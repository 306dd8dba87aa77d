#pragma once
// k-means for the compressors: k-means++ start, Lloyd iterations, empty clusters re-seeded
// with the point farthest from its centre; any k (fewer distinct points than k leaves the
// surplus centres unused). Rows of X are points.

#include <cstdint>
#include <vector>

#include <Eigen/Dense>

namespace roadlux::btf {

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct KMeans {
  RowMatrixXf centers;      // k x d
  std::vector<int> labels;  // per point
  int used = 0;             // clusters with points
  double sse = 0;           // sum of squared distances
};

KMeans kmeans(const RowMatrixXf& X, int k, int iterations, uint64_t seed);
// Nearest centre of each row (squared distance), in parallel.
void assign(const RowMatrixXf& X, const RowMatrixXf& centers, std::vector<int>* labels, std::vector<float>* dist2);

}  // namespace roadlux::btf
