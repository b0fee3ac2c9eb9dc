#include "posecompass/pipeline/content_hash.h"

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <vector>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

namespace fs = std::filesystem;

uint64_t HashFileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  PC_CHECK_INPUT(in.good(), "{}: cannot open the file to hash it", path.string());
  std::vector<char> buffer(1 << 20);
  uint64_t state = Fnv1a64({});
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto got = static_cast<size_t>(in.gcount());
    if (got == 0) break;
    state = Fnv1a64(std::string_view(buffer.data(), got), state);
  }
  PC_CHECK_INPUT(in.eof(), "{}: read error while hashing", path.string());
  return state;
}

}  // namespace

uint64_t Fnv1a64(std::string_view bytes, uint64_t state) {
  constexpr uint64_t kPrime = 0x100000001b3ULL;
  for (const char c : bytes) {
    state ^= static_cast<unsigned char>(c);
    state *= kPrime;
  }
  return state;
}

std::string HexHash(uint64_t hash) { return fmt::format("{:016x}", hash); }

std::string HashPath(const fs::path& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  PC_CHECK_INPUT(!ec && fs::exists(status), "{}: input not found", path.string());
  if (!fs::is_directory(status)) return HexHash(HashFileBytes(path));
  std::vector<fs::path> files;
  for (fs::recursive_directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file()) files.push_back(it->path());
  }
  PC_CHECK_INPUT(!ec, "{}: cannot list the folder: {}", path.string(), ec.message());
  std::sort(files.begin(), files.end());
  uint64_t state = Fnv1a64("folder\n");
  for (const fs::path& file : files) {
    const std::string line = fmt::format("{}\t{}\t{}\n",
                                         fs::relative(file, path).generic_string(),
                                         fs::file_size(file),
                                         HexHash(HashFileBytes(file)));
    state = Fnv1a64(line, state);
  }
  return HexHash(state);
}

}  // namespace posecompass
