#include "posecompass/ranking/pose_index.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

namespace posecompass {

namespace {

constexpr int kDims = 7;

// The 2N points of the tree: [2N, 7], (t / sigma_t, +/- 2 lambda q).
struct PointCloud {
  std::vector<std::array<double, kDims>> points;
  size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(size_t i, size_t dim) const { return points[i][dim]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

bool Before(const Neighbor& a, const Neighbor& b) {
  return a.distance < b.distance || (a.distance == b.distance && a.index < b.index);
}

// Keeps the k best (distance, index) pairs by exact hybrid distance. nanoflann
// calls addPoint with the squared lower bound; worstDist() answers with the
// (slightly inflated) square of the current k-th best exact distance, so no pose
// whose exact distance could still enter is pruned.
class HybridResultSet {
 public:
  HybridResultSet(const PoseIndex& index, const Pose& query, size_t k, std::ptrdiff_t exclude)
      : index_(index), query_(query), k_(k), exclude_(exclude) {
    best_.reserve(k + 1);
  }

  size_t size() const { return best_.size(); }
  bool full() const { return best_.size() == k_; }

  bool addPoint(double /*bound_squared*/, uint32_t point) {
    AddPose(point / 2);
    return true;
  }

  void AddPose(size_t pose_index) {
    if (static_cast<std::ptrdiff_t>(pose_index) == exclude_) return;
    for (const Neighbor& neighbor : best_) {
      if (neighbor.index == pose_index) return;  // the other sign, or a seed
    }
    const Neighbor candidate{
        pose_index,
        HybridDistance(query_, index_.poses()[pose_index], index_.sigma_t(), index_.lambda())};
    if (full() && !Before(candidate, best_.back())) return;
    auto position = std::upper_bound(best_.begin(), best_.end(), candidate, Before);
    best_.insert(position, candidate);
    if (best_.size() > k_) best_.pop_back();
    if (full()) {
      // Inflate a little so rounding in the bound (acos near 0) can never prune
      // a pose whose exact distance ties or beats the k-th best.
      const double radius = best_.back().distance * (1.0 + 1e-9) + 1e-9;
      worst_squared_ = radius * radius;
    }
  }

  double worstDist() const { return worst_squared_; }
  std::vector<Neighbor> Take() { return std::move(best_); }

 private:
  const PoseIndex& index_;
  const Pose& query_;
  size_t k_;
  std::ptrdiff_t exclude_;
  std::vector<Neighbor> best_;
  double worst_squared_ = std::numeric_limits<double>::infinity();
};

std::array<double, kDims> Embed(const Pose& pose, double sigma_t, double lambda, double sign) {
  const auto& q = pose.rotation;
  const double s = 2.0 * lambda * sign;
  return {pose.translation.x() / sigma_t,
          pose.translation.y() / sigma_t,
          pose.translation.z() / sigma_t,
          s * q.w(),
          s * q.x(),
          s * q.y(),
          s * q.z()};
}

}  // namespace

struct PoseIndex::Tree {
  using Adaptor = nanoflann::L2_Simple_Adaptor<double, PointCloud>;
  using KdTree = nanoflann::KDTreeSingleIndexAdaptor<Adaptor, PointCloud, kDims, uint32_t>;
  PointCloud cloud;
  std::unique_ptr<KdTree> tree;
};

PoseIndex::PoseIndex(std::vector<Pose> poses, double sigma_t, double lambda)
    : poses_(std::move(poses)),
      sigma_t_(sigma_t),
      lambda_(lambda),
      tree_(std::make_unique<Tree>()) {
  tree_->cloud.points.reserve(2 * poses_.size());
  for (const Pose& pose : poses_) {
    tree_->cloud.points.push_back(Embed(pose, sigma_t_, lambda_, 1.0));
    tree_->cloud.points.push_back(Embed(pose, sigma_t_, lambda_, -1.0));
  }
  tree_->tree = std::make_unique<Tree::KdTree>(
      kDims, tree_->cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  if (!poses_.empty()) tree_->tree->buildIndex();
}

PoseIndex::~PoseIndex() = default;
PoseIndex::PoseIndex(PoseIndex&&) noexcept = default;
PoseIndex& PoseIndex::operator=(PoseIndex&&) noexcept = default;

std::vector<Neighbor> PoseIndex::Nearest(const Pose& query,
                                         size_t k,
                                         std::ptrdiff_t exclude,
                                         const std::vector<Neighbor>* seeds) const {
  const size_t eligible =
      poses_.size() - (exclude >= 0 && static_cast<size_t>(exclude) < poses_.size() ? 1 : 0);
  k = std::min(k, eligible);
  if (k == 0) return {};
  HybridResultSet result(*this, query, k, exclude);
  if (seeds != nullptr) {
    for (const Neighbor& seed : *seeds) {
      if (seed.index < poses_.size()) result.AddPose(seed.index);
    }
  }
  const auto embedded = Embed(query, sigma_t_, lambda_, 1.0);
  tree_->tree->findNeighbors(result, embedded.data(), nanoflann::SearchParams());
  return result.Take();
}

std::vector<Neighbor> BruteForceNearest(const std::vector<Pose>& poses,
                                        const Pose& query,
                                        size_t k,
                                        double sigma_t,
                                        double lambda,
                                        std::ptrdiff_t exclude) {
  std::vector<Neighbor> all;
  all.reserve(poses.size());
  for (size_t j = 0; j < poses.size(); ++j) {
    if (static_cast<std::ptrdiff_t>(j) == exclude) continue;
    all.push_back({j, HybridDistance(query, poses[j], sigma_t, lambda)});
  }
  k = std::min(k, all.size());
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(k), all.end(), Before);
  all.resize(k);
  return all;
}

}  // namespace posecompass
