#include "subject_prefix.hpp"

namespace handpose::io::detail {

std::string CommonSubjectPrefix(const std::vector<std::string>& labels) {
  std::string prefix;
  for (const auto& l : labels) {
    const auto c = l.find(':');
    if (c == std::string::npos) continue;
    const std::string p = l.substr(0, c + 1);
    if (prefix.empty()) prefix = p;
    else if (prefix != p) return "";
  }
  return prefix;
}

}  // namespace handpose::io::detail
