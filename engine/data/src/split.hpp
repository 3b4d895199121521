// Field splitting shared by the data side's text readers (manifests, ground-truth CSVs, the
// newline-separated name lists stored in model files).
#pragma once

#include <string>
#include <vector>

namespace manitrack::data::detail {

// Splits `s` at every `sep`: n separators give n + 1 fields (an empty string gives one empty
// field). Carriage returns are dropped, so a CRLF file reads like an LF one.
inline std::vector<std::string> split_fields(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

}  // namespace manitrack::data::detail
