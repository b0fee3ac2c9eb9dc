// Structural similarity (SSIM) of two 1-channel images, as scikit-image computes it.
//
// The reference is scikit-image's
//   structural_similarity(im1, im2, gaussian_weights=True, sigma=1.5,
//                         use_sample_covariance=False, data_range=1)
// on float64 inputs: local means, variances and the covariance are Gaussian
// filtered (sigma 1.5, radius 5, so an 11x11 window; weights normalised to sum
// 1; scipy.ndimage's 'reflect' border, i.e. the edge pixel repeated:
// d c b a | a b c d | d c b a), with C1 = 0.01^2 and C2 = 0.03^2 (data range
// 1) and population (not sample) covariances. The mean SSIM averages the map
// over the pixels whose 11x11 window lies inside the image (a 5-pixel border is
// left out), so the border mode does not enter the mean at all.
//
// Filtering is separable and accumulates in double precision; the inputs are
// float, so the products x*x, y*y and x*y are exact. Results agree with
// scikit-image to about 1e-14 and are the same on every run. The filter streams
// over the rows through a ring of 11 filtered rows held in per-thread scratch
// memory, so repeated calls allocate nothing large (page faults, not
// arithmetic, dominated a naive version).
#pragma once

#include <vector>

#include "posecompass/image/image.h"

namespace posecompass {

// Constants of the SSIM used throughout the project.
struct SsimConstants {
  static constexpr double kSigma = 1.5;
  static constexpr int kRadius = 5;  // int(3.5 * sigma + 0.5): the window is 11x11
  static constexpr int kWindow = 2 * kRadius + 1;
  static constexpr double kC1 = 0.01 * 0.01;  // (K1 * data_range)^2
  static constexpr double kC2 = 0.03 * 0.03;  // (K2 * data_range)^2
};

// The normalised 1D Gaussian weights [kWindow], as scipy.ndimage builds them.
std::vector<double> SsimGaussianWeights();

// Mean SSIM of two images of the same size, 1 channel, at least 11x11 pixels.
// Throws InputError otherwise.
double Ssim(const Image& a, const Image& b);

// The full SSIM map [H, W, 1] (scikit-image's `full=True` output, borders
// included, with the 'reflect' border). Same requirements as Ssim().
Image SsimMap(const Image& a, const Image& b);

// Mean SSIM of `reference` against each image of `others`, in one pass: the
// reference's moments are filtered once for all of them (the observability
// score compares I+ and I- with the same I0). Element i equals
// Ssim(reference, *others[i]) bit for bit. Same requirements as Ssim().
std::vector<double> SsimAgainst(const Image& reference, const std::vector<const Image*>& others);

}  // namespace posecompass
