// Format detection and the file-level entry points.
#include "posecompass/scene/scene_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>
#include <string>

#include "posecompass/util/error.h"

namespace posecompass {
namespace {

struct FormatName {
  SceneFormat format;
  std::string_view name;
};
constexpr FormatName kFormatNames[] = {{SceneFormat::kAuto, "auto"},
                                       {SceneFormat::kPly, "ply"},
                                       {SceneFormat::kSplat, "splat"},
                                       {SceneFormat::kSpz, "spz"}};

std::string LowerExtension(std::string_view name) {
  std::string extension = std::filesystem::path(name).extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return extension;
}

bool HasPlyMagic(std::string_view bytes) {
  return bytes.starts_with("ply\n") || bytes.starts_with("ply\r\n");
}
bool HasSpzMagic(std::string_view bytes) {
  return bytes.starts_with("NGSP") || bytes.starts_with("\x1f\x8b");
}

// The extension decides for .ply, .spz and .splat (which has no magic of its
// own); any other name goes by the magic bytes.
SceneFormat DetectFormat(std::string_view bytes, std::string_view name) {
  const std::string extension = LowerExtension(name);
  if (extension == ".ply") return SceneFormat::kPly;
  if (extension == ".spz") return SceneFormat::kSpz;
  if (extension == ".splat") return SceneFormat::kSplat;
  if (HasPlyMagic(bytes)) return SceneFormat::kPly;
  if (HasSpzMagic(bytes)) return SceneFormat::kSpz;
  ThrowInputError(
      "{}: unknown scene format: neither PLY ('ply' magic) nor SPZ (NGSP or gzip magic); a "
      ".splat file needs the .splat extension",
      name);
}

std::string ReadWholeFile(const std::filesystem::path& path) {
  std::error_code ec;
  PC_CHECK_INPUT(std::filesystem::exists(path, ec), "{}: no such file", path.string());
  PC_CHECK_INPUT(std::filesystem::is_regular_file(path, ec),
                 "{}: is not a regular file (a folder?)",
                 path.string());
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  PC_CHECK_INPUT(file != nullptr, "{}: cannot open for reading", path.string());
  const auto size = std::filesystem::file_size(path, ec);
  PC_CHECK_INPUT(!ec, "{}: cannot read its size ({})", path.string(), ec.message());
  std::string bytes(static_cast<size_t>(size), '\0');
  const size_t got = std::fread(bytes.data(), 1, bytes.size(), file.get());
  PC_CHECK_INPUT(got == bytes.size() && std::fgetc(file.get()) == EOF,
                 "{}: read error (the file changed while being read?)",
                 path.string());
  return bytes;
}

}  // namespace

std::string_view SceneFormatName(SceneFormat format) {
  for (const FormatName& entry : kFormatNames) {
    if (entry.format == format) return entry.name;
  }
  return "?";
}

SceneFormat ParseSceneFormat(std::string_view name, std::string_view where) {
  for (const FormatName& entry : kFormatNames) {
    if (entry.name == name) return entry.format;
  }
  ThrowInputError("{}: unknown scene format '{}' (expected auto, ply, splat or spz)", where, name);
}

GaussianScene ReadSceneFromMemory(std::string_view bytes,
                                  std::string_view name,
                                  const SceneReadOptions& options,
                                  SceneReadSummary* summary) {
  const SceneFormat format =
      options.format == SceneFormat::kAuto ? DetectFormat(bytes, name) : options.format;
  switch (format) {
    case SceneFormat::kPly:
      return ReadPlyFromMemory(bytes, name, options, summary);
    case SceneFormat::kSplat:
      return ReadSplatFromMemory(bytes, name, options, summary);
    case SceneFormat::kSpz:
      return ReadSpzFromMemory(bytes, name, options, summary);
    case SceneFormat::kAuto:
      break;
  }
  ThrowInputError("{}: no scene format chosen", name);
}

GaussianScene ReadScene(const std::filesystem::path& path,
                        const SceneReadOptions& options,
                        SceneReadSummary* summary) {
  const std::string bytes = ReadWholeFile(path);
  return ReadSceneFromMemory(bytes, path.string(), options, summary);
}

}  // namespace posecompass
