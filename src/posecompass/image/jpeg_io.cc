// JPEG reading and writing through libjpeg-turbo's classic libjpeg API, and
// ReadImage, which picks PNG or JPEG by the signature bytes.
//
// libjpeg's default error handler prints the message and calls exit(). Ours
// (OnJpegError) keeps the message and longjmps back to the setjmp of the
// function below that called libjpeg. As in png_io.cc, those functions touch
// only plain data between setjmp and any libjpeg call (no object with a
// destructor lives in their frames), so a longjmp never skips a destructor;
// the owning objects (the libjpeg structs' cleanup, buffers) live in the callers.
// clang-format off
#include <cstdio>  // jpeglib.h needs FILE and size_t declared before it
#include <jpeglib.h>
#include <jerror.h>
// clang-format on

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "posecompass/image/image_io.h"
#include "posecompass/util/error.h"
#include "posecompass/util/files.h"

namespace posecompass {
namespace {

// Plain state shared with the error callbacks; no destructors.
struct JpegErrors {
  jpeg_error_mgr manager;  // first member: libjpeg hands back &manager as info->err
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {};  // the first error's message
};

[[noreturn]] void OnJpegError(j_common_ptr info) {
  auto* errors = reinterpret_cast<JpegErrors*>(info->err);
  (*info->err->format_message)(info, errors->message);
  std::longjmp(errors->jump, 1);
}

// libjpeg reports corrupt data as warnings and decodes on (a file cut short
// comes out with gray rows): every warning is an error here, except those that
// leave the pixels intact.
void OnJpegMessage(j_common_ptr info, int level) {
  if (level >= 0) return;  // trace messages
  const int code = info->err->msg_code;
  if (code == JWRN_EXTRANEOUS_DATA || code == JWRN_JFIF_MAJOR || code == JWRN_ADOBE_XFORM) return;
  OnJpegError(info);
}

void InstallErrors(JpegErrors* errors) {
  jpeg_std_error(&errors->manager);
  errors->manager.error_exit = OnJpegError;
  errors->manager.emit_message = OnJpegMessage;
}

struct JpegReadGuard {
  jpeg_decompress_struct info{};
  JpegErrors errors;
  JpegReadGuard() {
    InstallErrors(&errors);
    info.err = &errors.manager;
  }
  ~JpegReadGuard() { jpeg_destroy_decompress(&info); }  // safe on a zeroed struct
};

struct JpegWriteGuard {
  jpeg_compress_struct info{};
  JpegErrors errors;
  unsigned char* encoded = nullptr;  // malloc'ed by jpeg_mem_dest
  unsigned long encoded_size = 0;    // NOLINT(runtime/int): libjpeg's type
  JpegWriteGuard() {
    InstallErrors(&errors);
    info.err = &errors.manager;
  }
  ~JpegWriteGuard() {
    jpeg_destroy_compress(&info);
    std::free(encoded);
  }
};

// Reads the header and asks for RGB output. Returns false on a libjpeg error.
bool ReadJpegHeader(jpeg_decompress_struct* info, const unsigned char* data, size_t size) {
  if (setjmp(reinterpret_cast<JpegErrors*>(info->err)->jump)) return false;
  jpeg_create_decompress(info);
  jpeg_mem_src(info, data, static_cast<unsigned long>(size));  // NOLINT(runtime/int)
  jpeg_read_header(info, TRUE);
  info->out_color_space = JCS_RGB;  // gray is expanded; CMYK fails in jpeg_start_decompress
  return true;
}

// Decodes every row into `pixels` ([height, width, 3] bytes). Returns false on
// a libjpeg error or an output layout other than the header's RGB.
bool ReadJpegRows(jpeg_decompress_struct* info, unsigned char* pixels) {
  if (setjmp(reinterpret_cast<JpegErrors*>(info->err)->jump)) return false;
  const JDIMENSION width = info->image_width;
  const JDIMENSION height = info->image_height;
  jpeg_start_decompress(info);
  if (info->output_width != width || info->output_height != height ||
      info->output_components != 3) {
    return false;
  }
  while (info->output_scanline < height) {
    JSAMPROW row = pixels + static_cast<size_t>(info->output_scanline) * width * 3;
    jpeg_read_scanlines(info, &row, 1);
  }
  jpeg_finish_decompress(info);
  return true;
}

bool WriteJpegRows(JpegWriteGuard* guard,
                   const unsigned char* pixels,
                   int width,
                   int height,
                   int channels,
                   int quality) {
  jpeg_compress_struct* info = &guard->info;
  if (setjmp(guard->errors.jump)) return false;
  jpeg_create_compress(info);
  jpeg_mem_dest(info, &guard->encoded, &guard->encoded_size);
  info->image_width = static_cast<JDIMENSION>(width);
  info->image_height = static_cast<JDIMENSION>(height);
  info->input_components = channels;
  info->in_color_space = channels == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(info);
  jpeg_set_quality(info, quality, TRUE);
  for (int c = 0; c < info->num_components; ++c) {  // 4:4:4, no chroma subsampling
    info->comp_info[c].h_samp_factor = 1;
    info->comp_info[c].v_samp_factor = 1;
  }
  jpeg_start_compress(info, TRUE);
  const size_t row_bytes = static_cast<size_t>(width) * channels;
  while (info->next_scanline < info->image_height) {
    // libjpeg's row type is not const; it only reads the rows.
    JSAMPROW row = const_cast<unsigned char*>(pixels + info->next_scanline * row_bytes);
    jpeg_write_scanlines(info, &row, 1);
  }
  jpeg_finish_compress(info);
  return true;
}

bool HasPngSignature(std::string_view bytes) {
  return bytes.size() >= 8 && bytes.substr(0, 8) == std::string_view("\x89PNG\r\n\x1a\n", 8);
}

bool HasJpegSignature(std::string_view bytes) {
  return bytes.size() >= 3 && bytes.substr(0, 3) == std::string_view("\xFF\xD8\xFF", 3);
}

}  // namespace

Image ReadJpeg(const std::filesystem::path& path) {
  return DecodeJpeg(ReadTextFile(path), path.string());
}

Image DecodeJpeg(std::string_view bytes, const std::string& name) {
  PC_CHECK_INPUT(HasJpegSignature(bytes), "{}: not a JPEG file (bad signature)", name);
  JpegReadGuard guard;
  PC_CHECK_INPUT(
      ReadJpegHeader(
          &guard.info, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()),
      "{}: invalid JPEG: {}",
      name,
      guard.errors.message);
  const uint64_t pixel_count = uint64_t{guard.info.image_width} * guard.info.image_height;
  PC_CHECK_INPUT(pixel_count > 0 && pixel_count <= kMaxDecodedPixels,
                 "{}: JPEG of {}x{} pixels is empty or too large",
                 name,
                 guard.info.image_width,
                 guard.info.image_height);
  std::vector<unsigned char> pixels(pixel_count * 3);
  PC_CHECK_INPUT(ReadJpegRows(&guard.info, pixels.data()),
                 "{}: invalid JPEG: {}",
                 name,
                 guard.errors.message[0] != '\0' ? guard.errors.message : "unexpected layout");
  Image image(
      static_cast<int>(guard.info.image_width), static_cast<int>(guard.info.image_height), 3);
  std::transform(pixels.begin(), pixels.end(), image.data.begin(), [](unsigned char v) {
    return static_cast<float>(v) / 255.0f;
  });
  return image;
}

void WriteJpeg(const std::filesystem::path& path, const Image& image, int quality) {
  const std::string name = path.string();
  PC_CHECK_INPUT(image.width > 0 && image.height > 0, "{}: cannot write an empty image", name);
  PC_CHECK_INPUT(image.channels == 1 || image.channels == 3,
                 "{}: cannot write a JPEG with {} channels (expected 1 or 3)",
                 name,
                 image.channels);
  PC_CHECK_INPUT(
      quality >= 1 && quality <= 100, "{}: JPEG quality {} must be in [1, 100]", name, quality);
  PC_ASSERT(image.data.size() == image.pixels() * image.channels,
            "{}: image buffer does not match its {}x{}x{} shape",
            name,
            image.width,
            image.height,
            image.channels);
  std::vector<unsigned char> pixels(image.data.size());
  std::transform(image.data.begin(), image.data.end(), pixels.begin(), SampleToByte);
  JpegWriteGuard guard;
  PC_CHECK_INPUT(
      WriteJpegRows(&guard, pixels.data(), image.width, image.height, image.channels, quality),
      "{}: JPEG encoding failed: {}",
      name,
      guard.errors.message);
  WriteFileAtomic(path,
                  std::string_view(reinterpret_cast<const char*>(guard.encoded),
                                   static_cast<size_t>(guard.encoded_size)));
}

Image ReadImage(const std::filesystem::path& path) {
  const std::string bytes = ReadTextFile(path);
  const std::string name = path.string();
  if (HasPngSignature(bytes)) return DecodePng(bytes, name);
  if (HasJpegSignature(bytes)) return DecodeJpeg(bytes, name);
  ThrowInputError("{}: not a PNG or JPEG file (unknown signature)", name);
}

}  // namespace posecompass
