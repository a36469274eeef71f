// Guards every reader of outside files (io, mocap, touch, eyetracking) applies to hostile
// input: bounded quoting of file content in error messages, a JSON nesting limit,
// range-checked float -> integer casts and the shared limits documented in the format docs
// (docs/*-formats.md). In core so that the device modules need nothing but core.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

namespace handpose::input {

// At most this many characters of file content appear in one error message, so
// a 10^6-field row or an unrelated binary file never floods the terminal.
inline constexpr std::size_t kMaxQuotedChars = 100;

// JSON values nested deeper than this are refused before they are parsed
// (device formats nest 4 or 5 levels; printing or walking a 10^5-deep value
// would overflow the stack).
inline constexpr int kMaxJsonNesting = 64;

// The most frames a mocap reader allocates (frame indices are int); a file
// claiming more, or a frame range its rows do not cover, is an InputError.
inline constexpr std::int64_t kMaxMocapFrames = std::numeric_limits<int>::max();

// The most contacts touching at once in a touch log (a touch surface reports
// tens; the limit keeps frame lists proportional to the file).
inline constexpr int kMaxConcurrentContacts = 100;

// File content for a message: 'text' with control bytes written as \xNN, cut
// after kMaxQuotedChars characters with "... (N bytes)" appended.
std::string Quote(std::string_view content);

// The same cut without quotes, for text that is already framed (e.g. the
// what() of a parser that itself quotes a token).
std::string Cut(std::string_view content);

// Deepest [ / { nesting of a JSON text, not counting brackets in strings;
// stops scanning once `stop_above` is exceeded.
int JsonNestingDepth(std::string_view text, int stop_above);

// Parses one JSON text after checking its nesting; a syntax error or a too deep
// value is an InputError "FILE: RECORD: expected EXPECTED, got ..." with
// bounded quoting.
nlohmann::json ParseJson(std::string_view text, const std::string& file, const std::string& record,
                         const std::string& expected);

// A JSON value for a message (its dump, cut like Cut()).
std::string QuoteJson(const nlohmann::json& value);

// A double as an integer type when it is finite and inside the type's range
// (the cast itself is undefined behaviour otherwise); nullopt otherwise.
template <class Int>
std::optional<Int> ToIntegral(double v) {
  static_assert(std::numeric_limits<Int>::is_integer);
  if (!std::isfinite(v)) return std::nullopt;
  // min() is a power of two (exact as a double); max()+1 too, so compare against it with <.
  const double lo = static_cast<double>(std::numeric_limits<Int>::min());
  const double hi_excl = static_cast<double>(std::numeric_limits<Int>::max() / 2 + 1) * 2.0;
  if (!(v >= lo && v < hi_excl)) return std::nullopt;
  return static_cast<Int>(v);
}

}  // namespace handpose::input
