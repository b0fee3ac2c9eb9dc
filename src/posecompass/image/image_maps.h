// Per-pixel maps of the rendering-observability score (DESIGN.md §5): luminance,
// Sobel gradient magnitude, local entropy, the stereo ratio r and the gate w.
//
// Every function takes and returns 1-channel images [H, W, 1] unless said
// otherwise, and throws InputError on mismatched sizes or channel counts.
// All of them are deterministic and single-threaded (callers parallelise
// over candidates).
#pragma once

#include <array>

#include "posecompass/image/image.h"

namespace posecompass {

// Y = 0.299 R + 0.587 G + 0.114 B of a 3- or 4-channel image (alpha ignored),
// clamped to [0, 1]; a 1-channel image is only clamped. NaN becomes 0.
Image Luminance(const Image& color);

// |grad| = sqrt(gx^2 + gy^2) with the unnormalised 3x3 Sobel kernels
//   gx = [-1 0 1; -2 0 2; -1 0 1],  gy = gx^T  (x right, y down),
// and replicated borders (pixels outside the image take the nearest edge
// value). A horizontal ramp of slope k per pixel gives 8k inside, 4k at the
// left and right columns.
Image SobelMagnitude(const Image& gray);

// g_hat(x) = |grad(x)| / (mean_y |grad(y)| + 1e-8).
Image NormalizedGradient(const Image& gray);

// Side of the entropy window (9x9, radius 4) and its histogram size.
inline constexpr int kEntropyRadius = 4;
inline constexpr int kEntropyWindow = 2 * kEntropyRadius + 1;
inline constexpr int kEntropyBins = 256;

// The histogram bin of a luminance value: round(255 * clamp(y, 0, 1)), NaN in 0.
int EntropyBin(float y);

// Shannon entropy in bits of a histogram with at most 4096 samples in all.
// The n log2 n terms are rounded to fixed point (2^-40) and summed exactly as
// integers, so the result does not depend on the order of the bins: this is
// the definition LocalEntropy() follows to the last bit. It differs from
// -sum p log2 p in double precision by less than 1e-11.
double HistogramEntropyBits(const std::array<int, kEntropyBins>& counts);

// h(x): entropy in bits of the 256-bin histogram of EntropyBin(Y) over the
// 9x9 window around x, with replicated borders. Computed with a sliding
// histogram (an exact integer update per step), equal bit for bit to
// HistogramEntropyBits() of each window's histogram.
Image LocalEntropy(const Image& gray);

// r(x) = |I+(x) - I-(x)| / (|I+(x)| + |I-(x)| + 1e-8).
float StereoRatio(float plus, float minus);
Image StereoRatio(const Image& plus, const Image& minus);

// sig(z) = 1 / (1 + exp(-10 z)).
double Gate(double z);

// The thresholds of the three gates of w (DESIGN §5 defaults).
struct GateThresholds {
  double opacity = 0.5;       // accumulated opacity a of I0
  double luminance = 0.2;     // luminance b of I0
  double entropy_bits = 3.0;  // local entropy h of I0, bits
};

// The three gates of w at one pixel: sig(a - 0.5), sig(b - 0.2), sig(h - 3.0).
struct GateValues {
  double opacity = 0.0;    // sig(a - gates.opacity)
  double luminance = 0.0;  // sig(b - gates.luminance)
  double entropy = 0.0;    // sig(h - gates.entropy_bits)
  // w, multiplied in this order (the one product ObservabilityWeight returns).
  double Weight() const { return opacity * luminance * entropy; }
};
GateValues ObservabilityGates(double opacity,
                              double luminance,
                              double entropy_bits,
                              const GateThresholds& gates = {});

// w = sig(a - 0.5) * sig(b - 0.2) * sig(h - 3.0) for accumulated opacity a,
// luminance b and entropy h (bits); other thresholds through `gates`.
double ObservabilityWeight(double opacity,
                           double luminance,
                           double entropy_bits,
                           const GateThresholds& gates = {});
Image ObservabilityWeight(const Image& opacity,
                          const Image& luminance,
                          const Image& entropy,
                          const GateThresholds& gates = {});

// The mean over the pixels of every factor of w g_hat r and of their products
// (the breakdown of f_gs / s), each accumulated in double in row-major order.
struct ObservabilityMeans {
  double opacity_gate = 0.0;    // mean sig(a - 0.5)
  double luminance_gate = 0.0;  // mean sig(b - 0.2)
  double entropy_gate = 0.0;    // mean sig(h - 3.0)
  double weight = 0.0;          // mean w
  double gradient = 0.0;        // mean g_hat (1 by construction unless I0 is flat)
  double ratio = 0.0;           // mean r
  double gradient_ratio = 0.0;  // mean g_hat r
  double weighted = 0.0;        // mean w g_hat r: equals ObservabilityMaps::weighted_mean
  // Not factors of f_gs (g_hat divides them out), kept to tell views apart:
  double raw_gradient = 0.0;  // mean |grad I0| (Sobel magnitude, luminance per pixel)
  double opacity = 0.0;       // mean accumulated opacity a of I0
  double luminance = 0.0;     // mean luminance b of I0
  double entropy_bits = 0.0;  // mean local entropy h of I0, bits
};

// All maps of one candidate, computed together.
struct ObservabilityMaps {
  Image gradient;  // g_hat, [H, W, 1]
  Image ratio;     // r, [H, W, 1]
  Image entropy;   // h in bits, [H, W, 1]
  Image weight;    // w, [H, W, 1]
  // mean_x(w(x) * g_hat(x) * r(x)), accumulated in double in row-major order.
  double weighted_mean = 0.0;
};

// Computes the maps from the luminance of the central view I0 (`center`) and
// of the two offset views (`plus`, `minus`) and the accumulated opacity of
// I0, all [H, W, 1] of the same size. With `keep_maps` false only
// weighted_mean is filled (no per-pixel images are kept). The values equal
// those of the separate functions above composed per pixel. With `means`
// given, it receives the mean of every factor from the same per-pixel values
// (weighted_mean is the same to the last bit either way).
ObservabilityMaps ComputeObservabilityMaps(const Image& center,
                                           const Image& plus,
                                           const Image& minus,
                                           const Image& opacity,
                                           bool keep_maps = true,
                                           const GateThresholds& gates = {},
                                           ObservabilityMeans* means = nullptr);

}  // namespace posecompass
