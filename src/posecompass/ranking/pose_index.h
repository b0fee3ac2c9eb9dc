// Exact k-nearest-neighbour search under the hybrid pose distance of DESIGN §5,
// d = ||t_a - t_b|| / sigma_t + lambda * theta(R_a, R_b).
//
// Each training pose is stored twice in a 7-D k-d tree, as (t / sigma_t, 2 lambda q)
// and (t / sigma_t, -2 lambda q). For sign-aligned unit quaternions
// theta >= 2 ||q_a - q_b||, and a + b >= sqrt(a^2 + b^2), so the Euclidean
// distance between these vectors is a lower bound of d. The tree is searched with
// that bound against the current k-th best exact d, which keeps the search exact
// and fast when rotations vary.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "posecompass/geometry/pose.h"

namespace posecompass {

struct Neighbor {
  size_t index = 0;     // into the indexed poses
  double distance = 0;  // hybrid distance d
};

class PoseIndex {
 public:
  PoseIndex(std::vector<Pose> poses, double sigma_t, double lambda);
  ~PoseIndex();
  PoseIndex(PoseIndex&&) noexcept;
  PoseIndex& operator=(PoseIndex&&) noexcept;

  // The k nearest indexed poses to `query`, sorted by (distance, index): ties are
  // broken by index. `exclude` (if set) is an index that is never returned.
  // k is clipped to the number of eligible poses. `seeds` (optional) are indices
  // likely to be near, e.g. the previous query's neighbours: their exact distances
  // start the search with a tight k-th distance, which prunes more of the tree.
  // Seeds never change the answer.
  std::vector<Neighbor> Nearest(const Pose& query,
                                size_t k,
                                std::ptrdiff_t exclude = -1,
                                const std::vector<Neighbor>* seeds = nullptr) const;

  size_t size() const { return poses_.size(); }
  double sigma_t() const { return sigma_t_; }
  double lambda() const { return lambda_; }
  const std::vector<Pose>& poses() const { return poses_; }

 private:
  struct Tree;
  std::vector<Pose> poses_;
  double sigma_t_;
  double lambda_;
  std::unique_ptr<Tree> tree_;
};

// The same answer by brute force over every pose: the test oracle and the benchmark baseline.
std::vector<Neighbor> BruteForceNearest(const std::vector<Pose>& poses,
                                        const Pose& query,
                                        size_t k,
                                        double sigma_t,
                                        double lambda,
                                        std::ptrdiff_t exclude = -1);

}  // namespace posecompass
