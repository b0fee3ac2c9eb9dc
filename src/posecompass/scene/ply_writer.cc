// PLY writer: the graphdeco-inria binary layout, float32 little-endian.
#include <fmt/format.h>

#include <bit>
#include <cstring>
#include <string>

#include "posecompass/scene/scene_checks.h"
#include "posecompass/scene/scene_io.h"
#include "posecompass/util/files.h"

namespace posecompass {

static_assert(std::endian::native == std::endian::little,
              "the PLY writer copies floats as little-endian bytes");

std::string EncodePly(const GaussianScene& scene) {
  scene_internal::CheckShape(scene, "EncodePly");
  const size_t n = scene.size();
  const int k_count = scene.sh_coefficients();
  const int rest_count = 3 * (k_count - 1);

  std::string header = "ply\nformat binary_little_endian 1.0\n";
  header += fmt::format("element vertex {}\n", n);
  for (const char* name : {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"}) {
    header += fmt::format("property float {}\n", name);
  }
  for (int j = 0; j < rest_count; ++j) header += fmt::format("property float f_rest_{}\n", j);
  for (const char* name :
       {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) {
    header += fmt::format("property float {}\n", name);
  }
  header += "end_header\n";

  const size_t floats_per_vertex = 17 + static_cast<size_t>(rest_count);
  std::string bytes = header;
  bytes.resize(header.size() + n * floats_per_vertex * sizeof(float));
  char* out = bytes.data() + header.size();
  std::vector<float> row(floats_per_vertex, 0.0f);
  for (size_t i = 0; i < n; ++i) {
    float* v = row.data();
    for (int a = 0; a < 3; ++a) v[a] = scene.positions[3 * i + a];
    // v[3..5] are the normals, always zero.
    const float* sh = scene.sh.data() + 3 * i * static_cast<size_t>(k_count);  // [3, K]
    for (size_t c = 0; c < 3; ++c) v[6 + c] = sh[c * static_cast<size_t>(k_count)];
    for (int c = 0; c < 3; ++c) {
      for (int k = 1; k < k_count; ++k) v[9 + c * (k_count - 1) + k - 1] = sh[c * k_count + k];
    }
    float* tail = v + 9 + rest_count;
    tail[0] = scene.opacity_logits[i];
    for (int a = 0; a < 3; ++a) tail[1 + a] = scene.log_scales[3 * i + a];
    for (int a = 0; a < 4; ++a) tail[4 + a] = scene.rotations[4 * i + a];
    std::memcpy(out, row.data(), floats_per_vertex * sizeof(float));
    out += floats_per_vertex * sizeof(float);
  }
  return bytes;
}

void WritePly(const std::filesystem::path& path, const GaussianScene& scene) {
  WriteFileAtomic(path, EncodePly(scene));
}

}  // namespace posecompass
