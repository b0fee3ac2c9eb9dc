// PNG reading and writing through libpng's classic API.
//
// libpng reports errors by longjmp. The functions that call setjmp below touch
// only plain data between setjmp and any libpng call (no object with a
// destructor lives in their frames), so a longjmp never skips a destructor.
// Owning objects (buffers, the libpng structs' cleanup) live in the callers.
#include <png.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "posecompass/image/image_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

// Widest or tallest image we agree to decode (kMaxDecodedPixels bounds the
// area): guards against a header that claims gigantic dimensions in a file a
// few bytes long.
constexpr uint32_t kMaxSide = 1u << 16;

// Plain state shared with libpng's callbacks; no destructors.
struct PngContext {
  const unsigned char* input = nullptr;  // whole file (reading)
  size_t input_size = 0;
  size_t input_offset = 0;
  std::string* output = nullptr;  // encoded bytes (writing)
  char message[256] = {};         // first libpng error message
};

PngContext* ContextOf(png_structp png) { return static_cast<PngContext*>(png_get_io_ptr(png)); }

void OnError(png_structp png, png_const_charp message) {
  auto* context = static_cast<PngContext*>(png_get_error_ptr(png));
  std::snprintf(context->message, sizeof(context->message), "%s", message);
  png_longjmp(png, 1);
}

void OnWarning(png_structp, png_const_charp) {
  // Warnings (e.g. an incorrect sRGB profile) do not affect the pixels we read.
}

void ReadFromMemory(png_structp png, png_bytep data, size_t length) {
  PngContext* context = ContextOf(png);
  if (context->input_size - context->input_offset < length) {
    png_error(png, "file ends early");
  }
  std::memcpy(data, context->input + context->input_offset, length);
  context->input_offset += length;
}

void WriteToMemory(png_structp png, png_bytep data, size_t length) {
  PngContext* context = ContextOf(png);
  bool ok = true;
  try {
    context->output->append(reinterpret_cast<const char*>(data), length);
  } catch (...) {
    ok = false;  // never let an exception unwind through libpng's C frames
  }
  if (!ok) png_error(png, "out of memory");
}

void FlushMemory(png_structp) {}

// What the header says, after the transforms that expand everything to
// 8 or 16-bit gray, gray+alpha, RGB or RGBA samples.
struct PngLayout {
  uint32_t width = 0;
  uint32_t height = 0;
  int channels = 0;   // 1..4 after the transforms
  int bit_depth = 0;  // 8 or 16
  size_t row_bytes = 0;
};

// Reads the header and sets up the transforms. Returns false on a libpng error.
bool ReadPngHeader(png_structp png, png_infop info, PngLayout* layout) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_user_limits(png, kMaxSide, kMaxSide);
  png_read_info(png, info);
  const png_byte color_type = png_get_color_type(png, info);
  const png_byte bit_depth = png_get_bit_depth(png, info);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  // No gamma or colour-profile conversion: samples are read as stored.
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  layout->width = png_get_image_width(png, info);
  layout->height = png_get_image_height(png, info);
  layout->channels = png_get_channels(png, info);
  layout->bit_depth = png_get_bit_depth(png, info);
  layout->row_bytes = png_get_rowbytes(png, info);
  return true;
}

// Decodes every row. Returns false on a libpng error.
bool ReadPngRows(png_structp png, png_infop info, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, info);
  return true;
}

// Destroys the libpng read structs when the decoding frame is left.
struct PngReadGuard {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngReadGuard() { png_destroy_read_struct(&png, info ? &info : nullptr, nullptr); }
};

struct PngWriteGuard {
  png_structp png = nullptr;
  png_infop info = nullptr;
  ~PngWriteGuard() { png_destroy_write_struct(&png, info ? &info : nullptr); }
};

bool WritePngRows(
    png_structp png, png_infop info, const PngLayout& layout, int color_type, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  // zlib level 2 with the Sub and Up filters: about 6x faster than libpng's
  // defaults (level 6, all five filters tried per row) for files within about
  // 10 % of their size on renders and camera frames.
  png_set_compression_level(png, 2);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB | PNG_FILTER_UP);
  png_set_IHDR(png,
               info,
               layout.width,
               layout.height,
               8,
               color_type,
               PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, info);
  return true;
}

}  // namespace

Image ReadPng(const std::filesystem::path& path, bool keep_alpha) {
  return DecodePng(ReadTextFile(path), path.string(), keep_alpha);
}

Image DecodePng(std::string_view bytes, const std::string& name, bool keep_alpha) {
  PC_CHECK_INPUT(
      bytes.size() >= 8 && png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0,
      "{}: not a PNG file (bad signature)",
      name);

  PngContext context;
  context.input = reinterpret_cast<const unsigned char*>(bytes.data());
  context.input_size = bytes.size();
  PngReadGuard guard;
  guard.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &context, OnError, OnWarning);
  PC_CHECK_INPUT(guard.png != nullptr, "{}: cannot initialise the PNG decoder", name);
  guard.info = png_create_info_struct(guard.png);
  PC_CHECK_INPUT(guard.info != nullptr, "{}: cannot initialise the PNG decoder", name);
  png_set_read_fn(guard.png, &context, ReadFromMemory);

  PngLayout layout;
  PC_CHECK_INPUT(
      ReadPngHeader(guard.png, guard.info, &layout), "{}: invalid PNG: {}", name, context.message);
  const uint64_t pixel_count = uint64_t{layout.width} * layout.height;
  PC_CHECK_INPUT(pixel_count > 0 && pixel_count <= kMaxDecodedPixels,
                 "{}: PNG of {}x{} pixels is empty or too large",
                 name,
                 layout.width,
                 layout.height);
  PC_CHECK_INPUT(layout.channels >= 1 && layout.channels <= 4 &&
                     (layout.bit_depth == 8 || layout.bit_depth == 16),
                 "{}: unsupported PNG layout ({} channels, {} bits)",
                 name,
                 layout.channels,
                 layout.bit_depth);

  std::vector<unsigned char> buffer(layout.row_bytes * layout.height);
  std::vector<png_bytep> rows(layout.height);
  for (uint32_t y = 0; y < layout.height; ++y) rows[y] = buffer.data() + y * layout.row_bytes;
  PC_CHECK_INPUT(ReadPngRows(guard.png, guard.info, rows.data()),
                 "{}: invalid PNG: {}",
                 name,
                 context.message);

  // Gray+alpha -> gray and RGBA -> RGB unless the alpha channel is wanted.
  const int in_channels = layout.channels;
  const bool has_alpha = in_channels == 2 || in_channels == 4;
  const int out_channels = has_alpha && !keep_alpha ? in_channels - 1 : in_channels;
  Image image(static_cast<int>(layout.width), static_cast<int>(layout.height), out_channels);
  const bool wide = layout.bit_depth == 16;
  const float max_value = wide ? 65535.0f : 255.0f;
  float* out = image.data.data();
  for (uint32_t y = 0; y < layout.height; ++y) {
    const unsigned char* row = rows[y];
    for (uint32_t x = 0; x < layout.width; ++x) {
      for (int c = 0; c < out_channels; ++c) {
        const size_t sample = static_cast<size_t>(x) * in_channels + c;
        // 16-bit samples are big-endian in PNG.
        const unsigned value =
            wide ? (unsigned{row[2 * sample]} << 8) | row[2 * sample + 1] : unsigned{row[sample]};
        *out++ = static_cast<float>(value) / max_value;  // nearest float to v / max
      }
    }
  }
  return image;
}

void WritePng(const std::filesystem::path& path, const Image& image) {
  const std::string name = path.string();
  PC_CHECK_INPUT(image.width > 0 && image.height > 0, "{}: cannot write an empty image", name);
  PC_CHECK_INPUT(image.channels >= 1 && image.channels <= 4,
                 "{}: cannot write a PNG with {} channels (expected 1 to 4)",
                 name,
                 image.channels);
  PC_ASSERT(image.data.size() == image.pixels() * image.channels,
            "{}: image buffer does not match its {}x{}x{} shape",
            name,
            image.width,
            image.height,
            image.channels);
  static constexpr int kColorTypes[] = {
      PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGBA};

  PngLayout layout;
  layout.width = static_cast<uint32_t>(image.width);
  layout.height = static_cast<uint32_t>(image.height);
  layout.channels = image.channels;
  layout.bit_depth = 8;
  layout.row_bytes = static_cast<size_t>(image.width) * image.channels;
  std::vector<unsigned char> buffer(image.data.size());
  std::transform(image.data.begin(), image.data.end(), buffer.begin(), SampleToByte);
  std::vector<png_bytep> rows(layout.height);
  for (uint32_t y = 0; y < layout.height; ++y) rows[y] = buffer.data() + y * layout.row_bytes;

  std::string encoded;
  encoded.reserve(buffer.size() / 2 + 1024);
  PngContext context;
  context.output = &encoded;
  PngWriteGuard guard;
  guard.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &context, OnError, OnWarning);
  PC_CHECK_INPUT(guard.png != nullptr, "{}: cannot initialise the PNG encoder", name);
  guard.info = png_create_info_struct(guard.png);
  PC_CHECK_INPUT(guard.info != nullptr, "{}: cannot initialise the PNG encoder", name);
  png_set_write_fn(guard.png, &context, WriteToMemory, FlushMemory);
  PC_CHECK_INPUT(
      WritePngRows(guard.png, guard.info, layout, kColorTypes[image.channels - 1], rows.data()),
      "{}: PNG encoding failed: {}",
      name,
      context.message);
  WriteFileAtomic(path, encoded);
}

}  // namespace posecompass
