#include "point_kd_tree_2d.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "internal/flann_include.hpp"  // after the standard headers, see there

#include "engram/core/check.hpp"

namespace engram::registration {

namespace {

using Distance = flann::L2_Simple<float>;  // squared Euclidean; the simple form suits 2D
using Index = flann::KDTreeSingleIndex<Distance>;

// Leaves of at most this many points. Scans have a few hundred points: small leaves keep
// each query to a handful of distance evaluations.
constexpr int kLeafSize = 8;

// The nearest point closer than a bound. Starting the search with the bound as the "worst
// distance" lets the tree prune every branch beyond the correspondence gate, which is most of
// it, and keeps the one best point without FLANN's general result sets (which allocate).
class NearestWithinResultSet final : public flann::ResultSet<float> {
 public:
  explicit NearestWithinResultSet(float bound) : worst_(bound) {}
  bool full() const override { return true; }
  void addPoint(float distance, std::size_t index) override {
    if (distance < worst_) {
      worst_ = distance;
      index_ = static_cast<int>(index);
    }
  }
  float worstDist() const override { return worst_; }
  int index() const { return index_; }

 private:
  float worst_;
  int index_ = -1;
};

// The k nearest points, kept sorted in the caller's arrays by insertion (k is small).
class KNearestResultSet final : public flann::ResultSet<float> {
 public:
  KNearestResultSet(int capacity, int* indices, float* distances)
      : capacity_(capacity), indices_(indices), distances_(distances) {}
  bool full() const override { return count_ == capacity_; }
  void addPoint(float distance, std::size_t index) override {
    if (count_ == capacity_ && distance >= distances_[count_ - 1]) return;
    int slot = count_ < capacity_ ? count_++ : count_ - 1;
    while (slot > 0 && distances_[slot - 1] > distance) {
      distances_[slot] = distances_[slot - 1];
      indices_[slot] = indices_[slot - 1];
      --slot;
    }
    distances_[slot] = distance;
    indices_[slot] = static_cast<int>(index);
  }
  float worstDist() const override {
    return count_ < capacity_ ? std::numeric_limits<float>::max() : distances_[count_ - 1];
  }
  int count() const { return count_; }

 private:
  int capacity_;
  int* indices_;
  float* distances_;
  int count_ = 0;
};

}  // namespace

struct PointKdTree2d::Impl {
  std::vector<float> coordinates;  // x0 y0 x1 y1 ...: the FLANN matrix points into it
  std::unique_ptr<Index> index;
  flann::SearchParams exact{flann::FLANN_CHECKS_UNLIMITED, 0.0F, false};
};

PointKdTree2d::PointKdTree2d(const std::vector<Eigen::Vector2f>& points)
    : impl_(std::make_unique<Impl>()) {
  ENGRAM_CHECK(!points.empty(), "PointKdTree2d: no points");
  impl_->coordinates.reserve(2 * points.size());
  for (const Eigen::Vector2f& point : points) {
    ENGRAM_CHECK(point.allFinite(), "PointKdTree2d: non-finite point");
    impl_->coordinates.push_back(point.x());
    impl_->coordinates.push_back(point.y());
  }
  const flann::Matrix<float> dataset(impl_->coordinates.data(), points.size(), 2);
  impl_->index = std::make_unique<Index>(dataset, flann::KDTreeSingleIndexParams(kLeafSize, true));
  impl_->index->buildIndex();
}

PointKdTree2d::~PointKdTree2d() = default;

std::size_t PointKdTree2d::size() const {
  return impl_->coordinates.size() / 2;
}

int PointKdTree2d::nearestWithin(const Eigen::Vector2f& query, float max_squared_distance,
                                 float* squared_distance) const {
  NearestWithinResultSet result(max_squared_distance);
  impl_->index->findNeighbors(result, query.data(), impl_->exact);
  if (result.index() >= 0 && squared_distance != nullptr) *squared_distance = result.worstDist();
  return result.index();
}

int PointKdTree2d::nearestK(const Eigen::Vector2f& query, int k, int* indices,
                            float* squared_distances) const {
  ENGRAM_CHECK(k >= 1, "PointKdTree2d::nearestK: k = ", k);
  KNearestResultSet result(k, indices, squared_distances);
  impl_->index->findNeighbors(result, query.data(), impl_->exact);
  return result.count();
}

}  // namespace engram::registration
