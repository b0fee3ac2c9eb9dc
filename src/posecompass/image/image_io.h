// Image files: PNG (8-bit and 16-bit, gray, RGB, RGBA), JPEG (baseline and
// progressive, gray or colour) and NumPy .npy.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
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

// ReadPng on a file's bytes already in memory; `name` stands for the file in messages.
Image DecodePng(std::string_view bytes, const std::string& name, bool keep_alpha = false);

// Reads a JPEG as RGB floats in [0, 1] (sample / 255, no colour profile
// applied); gray JPEGs become 3 channels (the gray value repeated). Throws
// InputError naming the file if it does not decode (missing, not a JPEG,
// corrupt, cut short, CMYK).
Image ReadJpeg(const std::filesystem::path& path);
// ReadJpeg on a file's bytes already in memory; `name` stands for the file in messages.
Image DecodeJpeg(std::string_view bytes, const std::string& name);

// Writes an 8-bit baseline JPEG (1 channel as gray, 3 as RGB; no chroma
// subsampling) of `quality` in [1, 100], atomically. Values as WritePng.
void WriteJpeg(const std::filesystem::path& path, const Image& image, int quality = 95);

// Reads a camera image: PNG (as ReadPng) or JPEG (as ReadJpeg), chosen by the
// file's signature bytes, not its extension. Throws InputError naming the file
// for anything else.
Image ReadImage(const std::filesystem::path& path);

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

// Largest image (width x height) the PNG and JPEG readers agree to decode:
// guards against a header that claims gigantic dimensions in a file a few
// bytes long.
inline constexpr uint64_t kMaxDecodedPixels = uint64_t{1} << 28;

// The 8-bit sample the PNG and JPEG writers store for `value`:
// round(255 * clamp(value, 0, 1)), NaN as 0.
inline unsigned char SampleToByte(float value) {
  if (!(value > 0.0f)) return 0;  // also NaN
  if (value >= 1.0f) return 255;
  return static_cast<unsigned char>(std::lround(static_cast<double>(value) * 255.0));
}

}  // namespace posecompass
