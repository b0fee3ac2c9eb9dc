// Resampling to a given size, for loaders that feed images to a network.
//
// Both functions keep the channel count, accept any output size of at least
// 1x1 and treat pixel (x, y) as the square [x, x+1) x [y, y+1) (DESIGN.md §2).
#pragma once

#include "posecompass/image/image.h"

namespace posecompass {

// Area averaging: output pixel (x, y) is the mean of the input over its
// footprint [x * W/w, (x+1) * W/w) x [y * H/h, (y+1) * H/h), each input pixel
// weighted by how much of it the footprint covers (like OpenCV's INTER_AREA
// when shrinking). The right filter for downscaling: it does not alias, and
// an integer factor is a plain block mean. Upscaling with it replicates
// pixels (blending where a footprint straddles two of them).
Image ResizeArea(const Image& image, int width, int height);

// Bilinear interpolation between pixel centres: output pixel x samples the
// input at u = (x + 0.5) * W/w - 0.5, clamped to [0, W - 1] (the same for y);
// as OpenCV's INTER_LINEAR and PyTorch's align_corners=False. Best for
// upscaling or mild shrinking; it aliases when shrinking by more than 2.
Image ResizeBilinear(const Image& image, int width, int height);

}  // namespace posecompass
