#include "handpose/core/input_limits.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "handpose/core/error.hpp"

namespace handpose::input {

std::string Cut(std::string_view content) {
  std::string out;
  std::size_t shown = 0;
  for (const char ch : content) {
    if (shown == kMaxQuotedChars) break;
    const auto u = static_cast<unsigned char>(ch);
    if (u < 0x20 || u == 0x7f) {
      out += fmt::format("\\x{:02X}", u);
    } else {
      out += ch;
    }
    ++shown;
  }
  if (shown < content.size()) out += fmt::format("... ({} bytes)", content.size());
  return out;
}

std::string Quote(std::string_view content) { return "'" + Cut(content) + "'"; }

int JsonNestingDepth(std::string_view text, int stop_above) {
  int depth = 0;
  int deepest = 0;
  bool in_string = false;
  bool escaped = false;
  for (const char ch : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (ch == '\\') {
        escaped = true;
      } else if (ch == '"') {
        in_string = false;
      }
      continue;
    }
    if (ch == '"') {
      in_string = true;
    } else if (ch == '[' || ch == '{') {
      if (++depth > deepest) {
        deepest = depth;
        if (deepest > stop_above) return deepest;
      }
    } else if ((ch == ']' || ch == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

nlohmann::json ParseJson(std::string_view text, const std::string& file, const std::string& record,
                         const std::string& expected) {
  if (JsonNestingDepth(text, kMaxJsonNesting) > kMaxJsonNesting)
    throw InputError::At(file, record, fmt::format("{} nested at most {} levels deep", expected, kMaxJsonNesting),
                         "deeper nesting");
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for numbers beyond double
    // The library's text is short; the token it quotes after "last read:" is file content.
    const std::string_view what = e.what();
    const auto quoted = what.find("last read: ");
    const std::size_t keep = quoted == std::string_view::npos ? 0 : quoted + 11;
    throw InputError::At(file, record, expected, std::string(what.substr(0, keep)) + Cut(what.substr(keep)));
  }
}

std::string QuoteJson(const nlohmann::json& value) {
  // Values reach here only through ParseJson, so the recursive dump is bounded.
  return Cut(value.dump());
}

}  // namespace handpose::input
