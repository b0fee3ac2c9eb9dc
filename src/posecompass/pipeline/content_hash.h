// Content fingerprints of the files a pipeline stage reads: a 64-bit FNV-1a
// hash of the bytes, so a rerun can tell whether its inputs changed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace posecompass {

// FNV-1a (64-bit) of `bytes`, continuing from `state` (the offset basis by default).
uint64_t Fnv1a64(std::string_view bytes, uint64_t state = 0xcbf29ce484222325ULL);

// The hash of a file's bytes, or of a folder: every regular file under it, in
// sorted relative-path order, contributes its relative path, size and hash.
// 16 lowercase hex digits. Throws InputError naming the path if it is missing
// or unreadable.
std::string HashPath(const std::filesystem::path& path);

// 16 lowercase hex digits of a hash value.
std::string HexHash(uint64_t hash);

}  // namespace posecompass
