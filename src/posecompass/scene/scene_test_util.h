// Fixtures for the scene tests: random scenes, PLY files of any layout, and a
// small SPZ encoder (versions 2, 3 and 4) to make SPZ files from a scene.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "posecompass/scene/gaussians.h"

namespace posecompass::testing {

// A scene of `n` Gaussians with values in the ranges real scenes use; the
// same seed gives the same scene.
GaussianScene RandomScene(size_t n, int sh_degree, uint32_t seed);

struct PlyProperty {
  std::string type;  // "float", "double", "uchar", ...
  std::string name;
  bool is_list = false;
  std::string count_type = "uchar";  // lists only
};

struct PlyExtraElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;  // values are made up from the row index
};

struct PlyLayout {
  std::string format = "binary_little_endian";  // or "ascii", "binary_big_endian"
  std::vector<PlyProperty> vertex;              // in file order
  std::vector<PlyExtraElement> before;          // elements before the vertex element
  std::vector<PlyExtraElement> after;           // and after it
  std::vector<std::string> comments;
  bool crlf = false;  // header lines end in \r\n
};

// x y z nx ny nz f_dc_0..2 f_rest_* opacity scale_0..2 rot_0..3, all of `type`.
PlyLayout GraphdecoLayout(int sh_degree, const std::string& type = "float");
// x y z f_dc_0..2 opacity rot_0..3 scale_0..2 (splat-transform's order).
PlyLayout SplatTransformLayout();
// `layout`'s vertex properties in a shuffled order.
PlyLayout Shuffled(PlyLayout layout, uint32_t seed);

// The PLY file of `scene` in `layout`; properties the scene lacks get made-up
// values. `vertex_count` overrides the header's count (to make it lie).
std::string MakePly(const GaussianScene& scene,
                    const PlyLayout& layout,
                    long long vertex_count = -1);

// Encodes `scene` as SPZ of `version` 2, 3 (gzip) or 4 (zstd). The scene is
// in the PLY frame and turned into SPZ's right-up-back frame, unless
// `to_spz_frame` is false (then its values are written as they are).
std::string EncodeSpz(const GaussianScene& scene, int version, bool to_spz_frame = true);

// A gzip stream of `data`, and a zstd frame of it.
std::string Gzip(const std::string& data);
std::string ZstdFrame(const std::string& data);

// Exact equality of every array (NaN never equal).
void ExpectScenesEqual(const GaussianScene& expected, const GaussianScene& actual);

// The opacity of a logit, 1 / (1 + exp(-x)), as the readers' summaries see it.
inline double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// The shared data folder, or empty when it is absent.
std::filesystem::path SharedData();

}  // namespace posecompass::testing
