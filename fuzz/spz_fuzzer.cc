// Niantic .spz scenes (DESIGN §6): gzip versions 2-3 and zstd version 4, with
// and without drop_invalid. Mutations rarely keep a gzip stream valid, so an
// input without the gzip or NGSP magic is also taken as the content of a
// version 2-3 stream and read gzipped: that reaches the header and attribute
// decoding behind the decompression.
#include <zlib.h>

#include <string>

#include "fuzz/fuzz_target.h"
#include "posecompass/scene/scene_io.h"

namespace {

std::string Gzip(std::string_view data) {
  z_stream stream{};
  posecompass::fuzz::Check(deflateInit2(&stream, 1, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) ==
                           Z_OK);
  std::string out(deflateBound(&stream, data.size()), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  posecompass::fuzz::Check(deflate(&stream, Z_FINISH) == Z_STREAM_END);
  out.resize(stream.total_out);
  deflateEnd(&stream);
  return out;
}

void Read(std::string_view bytes) {
  for (const bool drop_invalid : {false, true}) {
    posecompass::SceneReadOptions options;
    options.drop_invalid = drop_invalid;
    posecompass::SceneReadSummary summary;
    posecompass::fuzz::ExpectOnlyInputError([&] {
      const posecompass::GaussianScene scene =
          posecompass::ReadSpzFromMemory(bytes, "fuzz.spz", options, &summary);
      posecompass::fuzz::Check(scene.size() == summary.gaussians);
    });
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = posecompass::fuzz::Bytes(data, size);
  Read(bytes);
  if (!bytes.starts_with("\x1f\x8b") && !bytes.starts_with("NGSP")) Read(Gzip(bytes));
  return 0;
}
