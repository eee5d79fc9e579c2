#include "kd_forest_index.hpp"

#include <algorithm>
#include <bitset>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <queue>
#include <random>
#include <unordered_map>

#include "engram/core/check.hpp"

namespace engram::dictionary {
namespace {

// Fixed seed: the trees, hence the approximate search results, are a function of the
// dictionary's content alone.
constexpr std::uint32_t kForestSeed = 0x5eedu;
// A leaf holds up to this many points before it splits (on insertion: twice as many).
constexpr std::size_t kLeafSize = 8;
// Mean and variance of a split are estimated on this many points (FLANN: 100).
constexpr std::size_t kSplitSample = 100;
// The split dimension is drawn among this many of highest variance (FLANN: 5).
constexpr std::size_t kSplitCandidates = 5;

struct Node {
  int split_dimension = -1;  // -1 for a leaf
  float split_value = 0.0F;
  int children[2] = {-1, -1};
  std::vector<int> points;  // leaf only
};

struct Branch {
  double bound;
  int tree;
  int node;
  bool operator>(const Branch& other) const {
    if (bound != other.bound) return bound > other.bound;
    return tree != other.tree ? tree > other.tree : node > other.node;
  }
};

class KdForestIndex final : public NearestNeighborIndex {
 public:
  KdForestIndex(const DescriptorFormat& format, int trees, int checks, double rebuild_factor)
      : NearestNeighborIndex(format),
        tree_count_(trees),
        checks_(checks),
        rebuild_factor_(rebuild_factor),
        dimension_(format.binary ? 8 * format.length : format.length) {}

  void addAll(const std::vector<WordId>& ids, const cv::Mat& rows) override;
  bool remove(WordId id) override;
  std::vector<Neighbor> knn(const cv::Mat& row, int k) const override;
  std::size_t size() const override { return point_of_word_.size(); }
  bool contains(WordId id) const override { return point_of_word_.count(id) > 0; }
  std::size_t rebuildCount() const override { return rebuild_count_; }

 private:
  using Tree = std::vector<Node>;

  float valueAt(const unsigned char* row, int dimension) const;
  double distance(const unsigned char* a, const unsigned char* b) const;
  const unsigned char* pointData(int point) const { return &data_[static_cast<std::size_t>(point) * row_bytes_]; }
  void chooseSplit(const std::vector<int>& points, std::size_t count, std::mt19937& random, Node& node) const;
  int buildNode(Tree& tree, std::vector<int> points, std::mt19937& random) const;
  void insert(Tree& tree, int point);
  void rebuild();
  void searchFrom(const unsigned char* query, int tree, int node, double bound, std::size_t k,
                  std::vector<Neighbor>& best, std::priority_queue<Branch, std::vector<Branch>, std::greater<>>& branches,
                  int& checked) const;

  int tree_count_;
  int checks_;
  double rebuild_factor_;
  int dimension_;  // split dimensions: bits for binary descriptors, values for float
  std::size_t row_bytes_ = 0;
  std::vector<unsigned char> data_;  // one row of row_bytes_ per point slot
  std::vector<WordId> word_of_point_;
  std::vector<char> removed_;
  std::unordered_map<WordId, int> point_of_word_;
  std::vector<Tree> trees_;
  std::mt19937 random_{kForestSeed};
  std::size_t size_at_last_build_ = 0;
  std::size_t rebuild_count_ = 0;
  // Per-query visit marks (a point appears once in every tree); knn() is logically const.
  mutable std::vector<std::uint32_t> visit_mark_;
  mutable std::uint32_t current_mark_ = 0;
};

float KdForestIndex::valueAt(const unsigned char* row, int dimension) const {
  if (format().binary) return static_cast<float>((row[dimension / 8] >> (dimension % 8)) & 1U);
  return reinterpret_cast<const float*>(row)[dimension];
}

double KdForestIndex::distance(const unsigned char* a, const unsigned char* b) const {
  if (format().binary) {
    std::size_t bits = 0;
    std::size_t i = 0;
    for (; i + 8 <= row_bytes_; i += 8) {  // 64 bits at a time
      std::uint64_t x = 0;
      std::uint64_t y = 0;
      std::memcpy(&x, a + i, 8);
      std::memcpy(&y, b + i, 8);
      bits += std::bitset<64>(x ^ y).count();
    }
    for (; i < row_bytes_; ++i) bits += std::bitset<8>(static_cast<unsigned>(a[i] ^ b[i])).count();
    return static_cast<double>(bits);
  }
  const float* x = reinterpret_cast<const float*>(a);
  const float* y = reinterpret_cast<const float*>(b);
  double sum = 0.0;
  for (int i = 0; i < dimension_; ++i) {
    const double difference = static_cast<double>(x[i]) - y[i];
    sum += difference * difference;
  }
  return sum;
}

// Split at the mean of a dimension drawn among those of highest variance, estimated on the
// first points (randomly ordered at build time).
void KdForestIndex::chooseSplit(const std::vector<int>& points, std::size_t count,
                                std::mt19937& random, Node& node) const {
  const std::size_t sample = std::min(count, kSplitSample);
  std::vector<double> mean(static_cast<std::size_t>(dimension_), 0.0);
  std::vector<double> variance(static_cast<std::size_t>(dimension_), 0.0);
  if (format().binary) {
    // A bit's mean is its frequency p of ones and its variance p (1 - p): one pass of counts.
    std::vector<int> ones(static_cast<std::size_t>(dimension_), 0);
    for (std::size_t i = 0; i < sample; ++i) {
      const unsigned char* row = pointData(points[i]);
      for (std::size_t byte = 0; byte < row_bytes_; ++byte) {
        for (int bit = 0; bit < 8; ++bit) ones[8 * byte + static_cast<std::size_t>(bit)] += (row[byte] >> bit) & 1;
      }
    }
    for (std::size_t d = 0; d < ones.size(); ++d) {
      mean[d] = static_cast<double>(ones[d]) / static_cast<double>(sample);
      variance[d] = mean[d] * (1.0 - mean[d]);
    }
  } else {
    for (std::size_t i = 0; i < sample; ++i) {
      const unsigned char* row = pointData(points[i]);
      for (int d = 0; d < dimension_; ++d) mean[static_cast<std::size_t>(d)] += valueAt(row, d);
    }
    for (double& value : mean) value /= static_cast<double>(sample);
    for (std::size_t i = 0; i < sample; ++i) {
      const unsigned char* row = pointData(points[i]);
      for (int d = 0; d < dimension_; ++d) {
        const double difference = valueAt(row, d) - mean[static_cast<std::size_t>(d)];
        variance[static_cast<std::size_t>(d)] += difference * difference;
      }
    }
  }
  std::vector<int> order(static_cast<std::size_t>(dimension_));
  std::iota(order.begin(), order.end(), 0);
  const std::size_t candidates = std::min(kSplitCandidates, order.size());
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(candidates), order.end(),
                    [&](int a, int b) {
                      const double va = variance[static_cast<std::size_t>(a)];
                      const double vb = variance[static_cast<std::size_t>(b)];
                      return va != vb ? va > vb : a < b;
                    });
  const int chosen = order[std::uniform_int_distribution<std::size_t>(0, candidates - 1)(random)];
  node.split_dimension = variance[static_cast<std::size_t>(chosen)] > 0.0 ? chosen : -1;
  node.split_value = static_cast<float>(mean[static_cast<std::size_t>(chosen)]);
}

int KdForestIndex::buildNode(Tree& tree, std::vector<int> points, std::mt19937& random) const {
  const int index = static_cast<int>(tree.size());
  tree.emplace_back();
  Node split;
  if (points.size() > kLeafSize) chooseSplit(points, points.size(), random, split);
  if (split.split_dimension < 0) {
    tree[static_cast<std::size_t>(index)].points = std::move(points);
    return index;
  }
  std::vector<int> sides[2];
  for (int point : points) {
    sides[valueAt(pointData(point), split.split_dimension) < split.split_value ? 0 : 1].push_back(point);
  }
  if (sides[0].empty() || sides[1].empty()) {
    // The float mean rounded onto the smallest value (adjacent floats): no split, a leaf.
    tree[static_cast<std::size_t>(index)].points = std::move(points);
    return index;
  }
  tree[static_cast<std::size_t>(index)].split_dimension = split.split_dimension;
  tree[static_cast<std::size_t>(index)].split_value = split.split_value;
  for (int side = 0; side < 2; ++side) {
    const int child = buildNode(tree, std::move(sides[side]), random);
    tree[static_cast<std::size_t>(index)].children[side] = child;
  }
  return index;
}

void KdForestIndex::insert(Tree& tree, int point) {
  const unsigned char* row = pointData(point);
  int node = 0;
  while (tree[static_cast<std::size_t>(node)].split_dimension >= 0) {
    const Node& inner = tree[static_cast<std::size_t>(node)];
    node = inner.children[valueAt(row, inner.split_dimension) < inner.split_value ? 0 : 1];
  }
  std::vector<int>& leaf = tree[static_cast<std::size_t>(node)].points;
  leaf.push_back(point);
  if (leaf.size() <= 2 * kLeafSize) return;
  // An overflowing leaf becomes a subtree of its own points.
  std::vector<int> points = std::move(leaf);
  leaf.clear();
  const int subtree = buildNode(tree, std::move(points), random_);
  tree[static_cast<std::size_t>(node)] = tree[static_cast<std::size_t>(subtree)];
  tree[static_cast<std::size_t>(subtree)] = Node{};  // left unused, reclaimed at the next rebuild
}

void KdForestIndex::rebuild() {
  // Compact: drop removed points, keep the others in insertion order.
  std::vector<unsigned char> data;
  std::vector<WordId> words;
  for (std::size_t point = 0; point < word_of_point_.size(); ++point) {
    if (removed_[point]) continue;
    const unsigned char* row = pointData(static_cast<int>(point));
    data.insert(data.end(), row, row + row_bytes_);
    words.push_back(word_of_point_[point]);
  }
  data_ = std::move(data);
  word_of_point_ = std::move(words);
  removed_.assign(word_of_point_.size(), 0);
  point_of_word_.clear();
  for (std::size_t point = 0; point < word_of_point_.size(); ++point) {
    point_of_word_[word_of_point_[point]] = static_cast<int>(point);
  }
  // Each tree sees the points in its own random order (unbiased split samples).
  std::mt19937 random(kForestSeed + static_cast<std::uint32_t>(rebuild_count_));
  trees_.assign(static_cast<std::size_t>(tree_count_), Tree{});
  for (Tree& tree : trees_) {
    std::vector<int> order(word_of_point_.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), random);
    buildNode(tree, std::move(order), random);
  }
  size_at_last_build_ = word_of_point_.size();
  ++rebuild_count_;
}

void KdForestIndex::addAll(const std::vector<WordId>& ids, const cv::Mat& rows) {
  if (ids.empty() && rows.empty()) return;
  checkRows(rows);
  ENGRAM_CHECK(static_cast<int>(ids.size()) == rows.rows, ids.size(), " ids for ", rows.rows, " rows");
  checkNewIds(ids, *this);
  row_bytes_ = rows.cols * rows.elemSize();
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const unsigned char* row = rows.ptr<unsigned char>(static_cast<int>(i));
    data_.insert(data_.end(), row, row + row_bytes_);
    const int point = static_cast<int>(word_of_point_.size());
    word_of_point_.push_back(ids[i]);
    removed_.push_back(0);
    point_of_word_[ids[i]] = point;
    for (Tree& tree : trees_) insert(tree, point);
  }
  if (trees_.empty() || static_cast<double>(word_of_point_.size()) >= rebuild_factor_ * size_at_last_build_) {
    rebuild();
  }
}

bool KdForestIndex::remove(WordId id) {
  const auto found = point_of_word_.find(id);
  if (found == point_of_word_.end()) return false;
  removed_[static_cast<std::size_t>(found->second)] = 1;
  point_of_word_.erase(found);
  return true;
}

void KdForestIndex::searchFrom(const unsigned char* query, int tree, int node, double bound, std::size_t k,
                               std::vector<Neighbor>& best,
                               std::priority_queue<Branch, std::vector<Branch>, std::greater<>>& branches,
                               int& checked) const {
  const Tree& nodes = trees_[static_cast<std::size_t>(tree)];
  while (nodes[static_cast<std::size_t>(node)].split_dimension >= 0) {
    const Node& inner = nodes[static_cast<std::size_t>(node)];
    const double difference = valueAt(query, inner.split_dimension) - inner.split_value;
    const int near_side = difference < 0.0 ? 0 : 1;
    // Every point across a bit split differs from the query on that bit, and a path never
    // splits twice on one bit (a side holds one value of it): +1 is an exact Hamming bound.
    const double crossing = format().binary ? 1.0 : difference * difference;
    branches.push({bound + crossing, tree, inner.children[1 - near_side]});
    node = inner.children[near_side];
  }
  for (int point : nodes[static_cast<std::size_t>(node)].points) {
    if (removed_[static_cast<std::size_t>(point)] || visit_mark_[static_cast<std::size_t>(point)] == current_mark_) continue;
    visit_mark_[static_cast<std::size_t>(point)] = current_mark_;
    ++checked;
    best.emplace_back(word_of_point_[static_cast<std::size_t>(point)], distance(query, pointData(point)));
    sortNeighbors(best);
    if (best.size() > k) best.pop_back();
  }
}

std::vector<Neighbor> KdForestIndex::knn(const cv::Mat& row, int k) const {
  ENGRAM_CHECK(k >= 0, "k = ", k);
  checkRows(row);
  ENGRAM_CHECK(row.rows == 1, "one query row expected, got ", row.rows);
  std::vector<Neighbor> best;
  if (k == 0 || point_of_word_.empty()) return best;
  const unsigned char* query = row.ptr<unsigned char>();
  const std::size_t wanted = static_cast<std::size_t>(k);
  if (checks_ == 0) {  // exhaustive
    for (const auto& [word, point] : point_of_word_) best.emplace_back(word, distance(query, pointData(point)));
    sortNeighbors(best);
    best.resize(std::min(best.size(), wanted));
    return best;
  }
  visit_mark_.resize(word_of_point_.size(), current_mark_);
  if (++current_mark_ == 0) {  // wrapped: reset the marks
    std::fill(visit_mark_.begin(), visit_mark_.end(), 0U);
    current_mark_ = 1;
  }
  std::priority_queue<Branch, std::vector<Branch>, std::greater<>> branches;
  int checked = 0;
  for (int tree = 0; tree < tree_count_; ++tree) searchFrom(query, tree, 0, 0.0, wanted, best, branches, checked);
  while (!branches.empty() && (checked < checks_ || best.size() < wanted)) {
    const Branch branch = branches.top();
    branches.pop();
    if (best.size() == wanted && branch.bound > best.back().second) break;
    searchFrom(query, branch.tree, branch.node, branch.bound, wanted, best, branches, checked);
  }
  return best;
}

}  // namespace

std::unique_ptr<NearestNeighborIndex> makeKdForestIndex(const DescriptorFormat& format, int trees,
                                                        int checks, double rebuild_factor) {
  return std::make_unique<KdForestIndex>(format, trees, checks, rebuild_factor);
}

}  // namespace engram::dictionary
