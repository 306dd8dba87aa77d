#include "kmeans.hpp"

#include <algorithm>
#include <limits>
#include <random>

#include <tbb/parallel_for.h>

namespace roadlux::btf {

void assign(const RowMatrixXf& X, const RowMatrixXf& C, std::vector<int>* labels, std::vector<float>* dist2) {
  const Eigen::Index n = X.rows(), k = C.rows();
  labels->resize(static_cast<size_t>(n));
  dist2->resize(static_cast<size_t>(n));
  const Eigen::VectorXf cn = C.rowwise().squaredNorm();
  constexpr Eigen::Index kBlock = 1024;
  tbb::parallel_for(Eigen::Index(0), (n + kBlock - 1) / kBlock, [&](Eigen::Index b) {
    const Eigen::Index r0 = b * kBlock, rows = std::min(kBlock, n - r0);
    // |x - c|^2 = |x|^2 - 2 x.c + |c|^2, the middle term as one matrix product.
    const Eigen::MatrixXf dots = X.middleRows(r0, rows) * C.transpose();
    for (Eigen::Index r = 0; r < rows; ++r) {
      const float xn = X.row(r0 + r).squaredNorm();
      int best = 0;
      float bd = std::numeric_limits<float>::infinity();
      for (Eigen::Index c = 0; c < k; ++c) {
        const float d = xn - 2 * dots(r, c) + cn(c);
        if (d < bd) bd = d, best = static_cast<int>(c);
      }
      (*labels)[static_cast<size_t>(r0 + r)] = best;
      (*dist2)[static_cast<size_t>(r0 + r)] = std::max(bd, 0.0f);
    }
  });
}

KMeans kmeans(const RowMatrixXf& X, int k, int iterations, uint64_t seed) {
  const Eigen::Index n = X.rows(), d = X.cols();
  KMeans out;
  k = std::max(1, std::min<int>(k, static_cast<int>(n)));
  out.centers = RowMatrixXf::Zero(k, d);
  std::mt19937_64 rng(seed);
  // k-means++: each next centre drawn with probability proportional to D^2.
  std::vector<float> mind(static_cast<size_t>(n), std::numeric_limits<float>::infinity());
  out.centers.row(0) = X.row(static_cast<Eigen::Index>(rng() % static_cast<uint64_t>(n)));
  int placed = 1;
  for (; placed <= k; ++placed) {
    const Eigen::RowVectorXf c = out.centers.row(placed - 1);
    double total = 0;
    tbb::parallel_for(Eigen::Index(0), n, [&](Eigen::Index i) {
      mind[static_cast<size_t>(i)] = std::min(mind[static_cast<size_t>(i)], (X.row(i) - c).squaredNorm());
    });
    if (placed == k) break;
    for (float m : mind) total += m;
    if (total <= 0) break;  // every point coincides with a centre: fewer distinct points than k
    double r = std::uniform_real_distribution<double>(0, total)(rng);
    Eigen::Index pick = n - 1;
    for (Eigen::Index i = 0; i < n; ++i) {
      r -= mind[static_cast<size_t>(i)];
      if (r <= 0) {
        pick = i;
        break;
      }
    }
    out.centers.row(placed) = X.row(pick);
  }
  const int active = std::min(placed, k);
  RowMatrixXf centers = out.centers.topRows(active);
  std::vector<float> dist2;
  for (int it = 0; it <= iterations; ++it) {
    assign(X, centers, &out.labels, &dist2);
    if (it == iterations) break;
    RowMatrixXf sum = RowMatrixXf::Zero(active, d);
    std::vector<int> count(static_cast<size_t>(active), 0);
    for (Eigen::Index i = 0; i < n; ++i) {
      sum.row(out.labels[static_cast<size_t>(i)]) += X.row(i);
      ++count[static_cast<size_t>(out.labels[static_cast<size_t>(i)])];
    }
    for (int c = 0; c < active; ++c) {
      if (count[static_cast<size_t>(c)] > 0) {
        centers.row(c) = sum.row(c) / static_cast<float>(count[static_cast<size_t>(c)]);
      } else {
        // Empty: re-seed with the point farthest from its centre, and take it out of its old one.
        const auto far = std::max_element(dist2.begin(), dist2.end()) - dist2.begin();
        centers.row(c) = X.row(far);
        dist2[static_cast<size_t>(far)] = 0;
      }
    }
  }
  out.centers = centers;
  out.used = 0;
  std::vector<char> seen(static_cast<size_t>(active), 0);
  out.sse = 0;
  for (size_t i = 0; i < out.labels.size(); ++i) {
    out.sse += dist2[i];
    if (!seen[static_cast<size_t>(out.labels[i])]) seen[static_cast<size_t>(out.labels[i])] = 1, ++out.used;
  }
  return out;
}

}  // namespace roadlux::btf
