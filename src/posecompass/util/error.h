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

// The exit status of a process stopped by PC_ASSERT (1 and 2 are the CLI's
// bad input and bad command line).
inline constexpr int kInternalErrorExitStatus = 3;

// Prints "internal error: <message> (<file>:<line>)" to stderr, flushes every
// stream and ends the process with kInternalErrorExitStatus.
[[noreturn]] void ExitWithInternalError(const char* file, int line, const std::string& message);

// ExitWithInternalError with a fmt-formatted message (what PC_ASSERT calls).
template <typename... Args>
[[noreturn]] void FailInternal(const char* file,
                               int line,
                               fmt::format_string<Args...> format,
                               Args&&... args) {
  ExitWithInternalError(file, line, fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace posecompass

// Throws InputError with the formatted message when `condition` is false.
#define PC_CHECK_INPUT(condition, ...)             \
  do {                                             \
    if (!(condition)) {                            \
      ::posecompass::ThrowInputError(__VA_ARGS__); \
    }                                              \
  } while (false)

// An internal invariant (a bug when false, whatever the input): stops the
// process with "internal error: <message> (<file>:<line>)" and exit status 3.
// Active in every build type. The message is a fmt format and its arguments.
#define PC_ASSERT(condition, ...)                                   \
  do {                                                              \
    if (!(condition)) {                                             \
      ::posecompass::FailInternal(__FILE__, __LINE__, __VA_ARGS__); \
    }                                                               \
  } while (false)
