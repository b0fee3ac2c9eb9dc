// Errors for bad user input, and checks for internal invariants.
#pragma once

#include <fmt/format.h>

#include <stdexcept>
#include <string>

namespace posecompass {

// Bad input from the user: a file, a flag or a value. The message names the
// file, line or field and what was expected; the CLI prints it as one line.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// Throws InputError with a fmt-formatted message.
template <typename... Args>
[[noreturn]] void ThrowInputError(fmt::format_string<Args...> format, Args&&... args) {
  throw InputError(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace posecompass

// Throws InputError with the formatted message when `condition` is false.
#define PC_CHECK_INPUT(condition, ...)           \
  do {                                           \
    if (!(condition)) {                          \
      ::posecompass::ThrowInputError(__VA_ARGS__); \
    }                                            \
  } while (false)
