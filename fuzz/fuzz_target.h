// What every fuzz target shares. A target feeds each input to the in-memory
// entry point of one reader. A malformed input must end in InputError; any
// other exception escapes LLVMFuzzerTestOneInput and aborts, so libFuzzer
// reports it, like a crash or a sanitizer report. Included by exactly one
// source file per fuzzer binary (it defines LLVMFuzzerInitialize).
#pragma once

#include <spdlog/spdlog.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string_view>

#include "posecompass/util/error.h"

namespace posecompass::fuzz {

// The input as bytes.
inline std::string_view Bytes(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Runs `parse()`, letting only InputError through.
template <typename Parse>
void ExpectOnlyInputError(Parse&& parse) {
  try {
    parse();
  } catch (const InputError&) {
    // The expected outcome for a malformed file.
  }
}

// A broken invariant of a successful parse: a finding, like a crash.
inline void Check(bool condition) {
  if (!condition) __builtin_trap();
}

// Returns `parse()` of text the project wrote itself (a round trip): here an
// InputError is a finding too.
template <typename Parse>
auto ExpectNoError(Parse&& parse) {
  try {
    return parse();
  } catch (const InputError& error) {
    std::fprintf(stderr, "round trip failed: %s\n", error.what());
    __builtin_trap();
  }
}

}  // namespace posecompass::fuzz

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  spdlog::set_level(spdlog::level::off);  // warnings for odd inputs are expected here
  return 0;
}
