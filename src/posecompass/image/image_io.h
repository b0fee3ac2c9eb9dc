// Image files: PNG (8-bit and 16-bit, gray, RGB, RGBA) and NumPy .npy.
#pragma once

#include <filesystem>

#include "posecompass/image/image.h"

namespace posecompass {

// Reads a PNG as floats in [0, 1]; gray stays 1 channel, RGBA drops alpha unless
// `keep_alpha`. Throws InputError naming the file if it does not decode.
Image ReadPng(const std::filesystem::path& path, bool keep_alpha = false);

// Writes an 8-bit PNG (1, 3 or 4 channels): round(255 * clamp(v, 0, 1)), atomically.
void WritePng(const std::filesystem::path& path, const Image& image);

// Writes a float32 .npy: shape [H, W, C], or [H, W] when C == 1, atomically.
void WriteNpy(const std::filesystem::path& path, const Image& image);

}  // namespace posecompass
