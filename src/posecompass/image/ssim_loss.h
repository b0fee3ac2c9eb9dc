// The photometric training loss of 3D Gaussian Splatting, as
// graphdeco-inria/gaussian-splatting trains with (train.py), and its gradient
// with respect to the rendered image:
//
//   loss = (1 - lambda) * L1 + lambda * (1 - SSIM),   lambda = 0.2 (opt.lambda_dssim)
//
// L1 is utils/loss_utils.py's l1_loss: the mean of |render - target| over every
// value. SSIM is loss_utils.py's ssim(render, target): per channel, an 11x11
// Gaussian window (sigma 1.5; the 1D weights exp(-x^2 / (2 sigma^2)), x = -5..5,
// normalised to sum 1, and their outer product) applied as
// F.conv2d(x, window, padding=5, groups=C), i.e. a 'same'-size filter with
// zero padding: near the border the window reaches outside the image, where
// values count as 0. With G* that filter,
//
//   mu_x = G*x,  sigma_x^2 = G*(x^2) - mu_x^2,  sigma_xy = G*(xy) - mu_x mu_y,
//   map  = ((2 mu_x mu_y + C1)(2 sigma_xy + C2)) /
//          ((mu_x^2 + mu_y^2 + C1)(sigma_x^2 + sigma_y^2 + C2)),
//
// C1 = 0.01^2, C2 = 0.03^2, and SSIM is the mean of the map over every pixel
// and channel, border pixels included. This is NOT the SSIM of ssim.h
// (scikit-image's, with a reflected border and a mean that leaves out a
// 5-pixel frame, used by the observability score): the two give different
// numbers on the same images.
//
// The gradient (x = render, y = target, N values, S the map at pixel p):
//   dL1/dx   = sign(x - y) / N, with sign(0) = 0 as torch.sign;
//   dSSIM/dx = (1/N) (G * dS/dmu_x + 2 x G * dS/dE[x^2] + y G * dS/dE[xy]),
// where dS/dmu_x, dS/dE[x^2] and dS/dE[xy] are the partial derivatives of the
// map at each pixel with respect to its filtered moments, and G* filters them
// back (the transpose of a zero-padded filter with a symmetric kernel is the
// same filter). This is what torch's autograd computes through graphdeco's
// ssim().
//
// Precision: the filtering and the per-pixel map are float, as graphdeco's
// float32 tensors are (and twice as fast as double in the vector units); the
// means are accumulated in double, per row and then the rows in order. Float's
// weak spot is sigma^2 = E[x^2] - mu^2 where the image is flat: its rounding
// (about 1e-7 for values in [0, 1]) against C2 = 9e-4 changes the map there by
// up to about 1e-4 relative; graphdeco's float32 SSIM has the same error. In
// the tests, against a double-precision implementation, the loss is within
// 1e-8 and the gradient within 3e-7 of its largest component on random
// images; on smooth images with flat areas, within 4e-7 and 6e-5, a little
// closer than torch's own float32 (5e-7 and 1.1e-4 there).
//
// Filtering is separable (11 + 11 taps instead of 121), on planes of one channel
// with the zero padding stored beside each row; rows are processed in
// parallel with TBB (in the caller's task arena). Every value is computed the
// same way whatever the number of threads, so the results are the same bytes
// for any thread count.
#pragma once

#include <memory>

#include "posecompass/image/image.h"

namespace posecompass {

// graphdeco's opt.lambda_dssim: the weight of (1 - SSIM) in the loss.
inline constexpr double kGraphdecoLambdaDssim = 0.2;

struct TrainingLoss {
  double loss = 0.0;  // (1 - lambda) * l1 + lambda * (1 - ssim)
  double l1 = 0.0;    // mean |render - target| over every value
  double ssim = 0.0;  // mean of graphdeco's SSIM map over every pixel and channel
};

// The buffers of ComputeTrainingLoss, kept between calls so that a training
// loop allocates nothing after its first iteration (about 10 float planes of
// one channel: 12 MB at 640x480). Not thread safe: one per concurrent caller.
class TrainingLossWorkspace {
 public:
  TrainingLossWorkspace();
  ~TrainingLossWorkspace();
  TrainingLossWorkspace(TrainingLossWorkspace&&) noexcept;
  TrainingLossWorkspace& operator=(TrainingLossWorkspace&&) noexcept;

  struct Buffers;  // defined in ssim_loss.cc

 private:
  friend Buffers& WorkspaceBuffers(TrainingLossWorkspace* workspace);
  std::unique_ptr<Buffers> buffers_;
};

// The training loss of `render` against `target` (graphdeco's, above), with
// `lambda_dssim` in [0, 1] (kGraphdecoLambdaDssim for graphdeco's). Both images
// need the same width, height and channels and at least one value; otherwise
// InputError names both sizes. When `gradient` is not null it is resized to
// render's shape and receives dLoss/drender [H, W, C]; it must not be `render`
// or `target`. Any size works, including images smaller than the window.
TrainingLoss ComputeTrainingLoss(const Image& render,
                                 const Image& target,
                                 double lambda_dssim,
                                 Image* gradient,
                                 TrainingLossWorkspace* workspace);

// The same with a workspace private to the calling thread (kept for the
// thread's lifetime).
TrainingLoss ComputeTrainingLoss(const Image& render,
                                 const Image& target,
                                 double lambda_dssim,
                                 Image* gradient);

// graphdeco's SSIM alone: the mean of its map over every pixel and channel.
// Same requirements as ComputeTrainingLoss.
double GraphdecoSsim(const Image& a, const Image& b);

}  // namespace posecompass
