// Number formatting and parsing: shortest round-trip decimals, strict parsing.
#pragma once

#include <string>
#include <string_view>

namespace posecompass {

// Shortest decimal that reads back as the same double (std::to_chars).
std::string FormatDouble(double value);

// Parses the whole of `text` (surrounding blanks allowed) as a double.
// Returns false on anything else (empty, trailing characters, overflow).
bool ParseDouble(std::string_view text, double* value);

// Parses a double or throws InputError naming `where` (e.g. "file.csv:12 column tx").
double ParseDoubleOrThrow(std::string_view text, std::string_view where);

// Parses a non-negative integer or throws InputError naming `where`.
long long ParseIntOrThrow(std::string_view text, std::string_view where);

// Trims spaces, tabs and carriage returns on both sides.
std::string_view Trim(std::string_view text);

}  // namespace posecompass
