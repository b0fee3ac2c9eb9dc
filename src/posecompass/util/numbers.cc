#include "posecompass/util/numbers.h"

#include <array>
#include <charconv>
#include <cmath>

#include "posecompass/util/error.h"

namespace posecompass {

std::string FormatDouble(double value) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

std::string_view Trim(std::string_view text) {
  const auto is_blank = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!text.empty() && is_blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_blank(text.back())) text.remove_suffix(1);
  return text;
}

bool ParseDouble(std::string_view text, double* value) {
  text = Trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), *value);
  return result.ec == std::errc() && result.ptr == text.data() + text.size();
}

double ParseDoubleOrThrow(std::string_view text, std::string_view where) {
  double value = 0.0;
  PC_CHECK_INPUT(ParseDouble(text, &value), "{}: expected a number, got '{}'", where, Trim(text));
  return value;
}

long long ParseIntOrThrow(std::string_view text, std::string_view where) {
  text = Trim(text);
  long long value = 0;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  PC_CHECK_INPUT(result.ec == std::errc() && result.ptr == text.data() + text.size() && value >= 0,
                 "{}: expected a non-negative integer, got '{}'",
                 where,
                 text);
  return value;
}

}  // namespace posecompass
