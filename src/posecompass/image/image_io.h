// Image files: PNG (8-bit and 16-bit, gray, RGB, RGBA) and NumPy .npy.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/image/image.h"

namespace posecompass {

// Reads a PNG as floats in [0, 1] (sample / 255 or / 65535, no gamma or colour
// profile applied). Bit depths 1 to 16; gray stays 1 channel, RGB 3 channels,
// palette images become RGB. Gray+alpha, RGBA and palette or gray/RGB images
// with a tRNS transparency chunk drop the alpha unless `keep_alpha` (then
// 2 or 4 channels). Throws InputError naming the file if it does not decode
// (missing, not a PNG, corrupt, cut short).
Image ReadPng(const std::filesystem::path& path, bool keep_alpha = false);

// Writes an 8-bit PNG (1, 3 or 4 channels; 2 is written as gray+alpha):
// round(255 * clamp(v, 0, 1)), NaN as 0, atomically.
void WritePng(const std::filesystem::path& path, const Image& image);

// Writes a float32 .npy: shape [H, W, C], or [H, W] when C == 1, atomically.
// The bytes are those numpy's np.save writes (format 1.0, little-endian).
void WriteNpy(const std::filesystem::path& path, const Image& image);

// Reads a float32 ('<f4', C order) .npy of shape [H, W] (1 channel) or
// [H, W, C]; throws InputError naming the file on anything else.
Image ReadNpy(const std::filesystem::path& path);

// The .npy format 1.0 header (magic to newline) for a '<f4' C-order array of
// `shape`, padded so the data starts at a multiple of 64 bytes.
std::string NpyHeader(const std::vector<int>& shape);

}  // namespace posecompass
