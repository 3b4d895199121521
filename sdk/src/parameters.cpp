#include "manitrack/sdk/parameters.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "manitrack/sdk/error.hpp"

namespace manitrack {
namespace {

bool parse_int(const std::string& s, long long& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtoll(s.c_str(), &end, 10);
  return errno == 0 && end == s.c_str() + s.size();
}

bool parse_real(const std::string& s, double& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return errno == 0 && end == s.c_str() + s.size() && std::isfinite(out);
}

bool parse_bool(const std::string& s, bool& out) {
  if (s == "true" || s == "1" || s == "yes" || s == "on") { out = true; return true; }
  if (s == "false" || s == "0" || s == "no" || s == "off") { out = false; return true; }
  return false;
}

// A parsed range: each side is absent (unbounded), inclusive or exclusive.
struct Range {
  bool has_low = false, has_high = false, low_inclusive = true, high_inclusive = true;
  double low = 0, high = 0;
  std::string low_text, high_text;
};

std::string trimmed(const std::string& s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return {};
  return s.substr(a, s.find_last_not_of(" \t") - a + 1);
}

// "" on success, else what is wrong with the text.
std::string parse_range(const std::string& text, ParameterType type, Range& r) {
  const std::string t = trimmed(text);
  const auto comma = t.find(',');
  if (t.size() < 3 || (t.front() != '[' && t.front() != '(') || (t.back() != ']' && t.back() != ')') ||
      comma == std::string::npos || t.find(',', comma + 1) != std::string::npos) {
    return "range '" + text + "' is not an interval such as [1, 100] or (0, ) ";
  }
  r.low_inclusive = t.front() == '[';
  r.high_inclusive = t.back() == ']';
  r.low_text = trimmed(t.substr(1, comma - 1));
  r.high_text = trimmed(t.substr(comma + 1, t.size() - comma - 2));
  auto bound = [&](const std::string& s, bool& has, double& v) -> bool {
    if (s.empty()) return true;
    has = true;
    long long i = 0;
    if (type == ParameterType::Int) {
      if (!parse_int(s, i)) return false;
      v = static_cast<double>(i);
      return true;
    }
    return parse_real(s, v);
  };
  if (!bound(r.low_text, r.has_low, r.low) || !bound(r.high_text, r.has_high, r.high)) {
    return std::string("range '") + text + "' has a bound that is not " +
           (type == ParameterType::Int ? "an integer" : "a finite number");
  }
  if (r.has_low && r.has_high && (r.low > r.high || (r.low == r.high && !(r.low_inclusive && r.high_inclusive)))) {
    return "range '" + text + "' is empty";
  }
  return {};
}

}  // namespace

std::string check_range(const ParameterSpec& spec) {
  if (spec.range.empty()) return {};
  if (spec.type != ParameterType::Int && spec.type != ParameterType::Real) {
    return "a range is declared, but the parameter is " + std::string(to_string(spec.type)) + ", not int or real";
  }
  Range r;
  return parse_range(spec.range, spec.type, r);
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

namespace {
// The edit distance of a and b if it is at most k, else k + 1 (Ukkonen's band): a cell (i, j)
// with |i - j| > k cannot hold a value <= k, and once a whole row exceeds k so does the end.
// O(k min(|a|, |b|)) instead of O(|a| |b|); nearest_names asks only whether a candidate is
// within its bound, so the answer is the same as with edit_distance.
std::size_t edit_distance_within(const std::string& a, const std::string& b, std::size_t k) {
  const std::size_t n = a.size(), m = b.size();
  const std::size_t over = k + 1;
  if ((n > m ? n - m : m - n) > k) return over;
  std::vector<std::size_t> prev(m + 1, over), cur(m + 1, over);
  for (std::size_t j = 0; j <= std::min(m, k); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= n; ++i) {
    const std::size_t lo = i > k ? i - k : 1;
    const std::size_t hi = std::min(m, i + k);
    cur[lo - 1] = lo == 1 ? std::min(i, over) : over;
    std::size_t row_min = cur[lo - 1];
    for (std::size_t j = lo; j <= hi; ++j) {
      std::size_t v = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      v = std::min(v, prev[j] + 1);
      v = std::min(v, cur[j - 1] + 1);
      v = std::min(v, over);
      cur[j] = v;
      row_min = std::min(row_min, v);
    }
    if (hi < m) cur[hi + 1] = over;  // the next row reads it; it may hold a value of row i - 2
    if (row_min > k) return over;
    std::swap(prev, cur);
  }
  return prev[m];
}
}  // namespace

std::vector<std::string> nearest_names(const std::string& name, const std::vector<std::string>& candidates,
                                       std::size_t max_count) {
  const std::size_t limit = std::max<std::size_t>(2, name.size() / 2);
  std::vector<std::pair<std::size_t, std::size_t>> scored;  // (distance, index in candidates)
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const std::size_t d = edit_distance_within(name, candidates[i], limit);
    if (d <= limit) scored.emplace_back(d, i);
  }
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::string> out;
  for (const auto& [d, i] : scored) {
    if (out.size() == max_count) break;
    if (std::find(out.begin(), out.end(), candidates[i]) == out.end()) out.push_back(candidates[i]);
  }
  return out;
}

const char* to_string(ParameterType type) {
  switch (type) {
    case ParameterType::Int: return "int";
    case ParameterType::Real: return "real";
    case ParameterType::Bool: return "bool";
    case ParameterType::String: return "string";
  }
  return "unknown";
}

std::string check_value(const ParameterSpec& spec, const std::string& value) {
  long long i = 0;
  double d = 0;
  bool b = false;
  switch (spec.type) {
    case ParameterType::Int:
      if (!parse_int(value, i)) return "expected an integer, found '" + value + "'";
      d = static_cast<double>(i);
      break;
    case ParameterType::Real:
      if (!parse_real(value, d)) return "expected a finite real number, found '" + value + "'";
      break;
    case ParameterType::Bool:
      if (!parse_bool(value, b)) return "expected true or false, found '" + value + "'";
      break;
    case ParameterType::String:
      if (!spec.choices.empty() &&
          std::find(spec.choices.begin(), spec.choices.end(), value) == spec.choices.end()) {
        std::string list;
        for (const auto& c : spec.choices) list += (list.empty() ? "" : ", ") + c;
        return "expected one of {" + list + "}, found '" + value + "'";
      }
      break;
  }
  if (!spec.range.empty() && (spec.type == ParameterType::Int || spec.type == ParameterType::Real)) {
    Range r;
    if (!parse_range(spec.range, spec.type, r).empty()) return "the declared range '" + spec.range + "' is invalid";
    const bool below = r.has_low && (r.low_inclusive ? d < r.low : d <= r.low);
    const bool above = r.has_high && (r.high_inclusive ? d > r.high : d >= r.high);
    if (below || above) return "expected a value in " + trimmed(spec.range) + ", found " + value;
  }
  return {};
}

ParameterValues::ParameterValues(std::map<std::string, std::string> values, std::string context)
    : values_(std::move(values)), context_(std::move(context)) {}

bool ParameterValues::has(const std::string& name) const { return values_.count(name) != 0; }

const std::string& ParameterValues::raw(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) {
    throw Error("parameter '" + name + "' is not set" + (context_.empty() ? "" : " in " + context_) +
                " (a plugin asked for a parameter it did not declare)");
  }
  return it->second;
}

std::string ParameterValues::get_string(const std::string& name) const { return raw(name); }

long long ParameterValues::get_int(const std::string& name) const {
  long long v = 0;
  if (!parse_int(raw(name), v)) {
    throw Error("parameter '" + name + "'" + (context_.empty() ? "" : " in " + context_) +
                ": expected an integer, found '" + raw(name) + "'");
  }
  return v;
}

double ParameterValues::get_real(const std::string& name) const {
  double v = 0;
  if (!parse_real(raw(name), v)) {
    throw Error("parameter '" + name + "'" + (context_.empty() ? "" : " in " + context_) +
                ": expected a finite real number, found '" + raw(name) + "'");
  }
  return v;
}

bool ParameterValues::get_bool(const std::string& name) const {
  bool v = false;
  if (!parse_bool(raw(name), v)) {
    throw Error("parameter '" + name + "'" + (context_.empty() ? "" : " in " + context_) +
                ": expected true or false, found '" + raw(name) + "'");
  }
  return v;
}

ParameterValues resolve_parameters(const std::vector<ParameterSpec>& specs,
                                   const std::map<std::string, std::string>& given,
                                   const std::string& context) {
  std::map<std::string, std::string> out;
  for (const auto& s : specs) out[s.name] = s.default_value;
  for (const auto& given_entry : given) {
    // Plain references, not a structured binding: C++17 lambdas cannot capture bindings (clang).
    const std::string& name = given_entry.first;
    const std::string& value = given_entry.second;
    auto it = std::find_if(specs.begin(), specs.end(), [&](const ParameterSpec& s) { return s.name == name; });
    if (it == specs.end()) {
      std::vector<std::string> names;
      for (const auto& s : specs) names.push_back(s.name);
      const std::vector<std::string> near = nearest_names(name, names, 1);
      std::string names_list;
      for (const auto& n : names) names_list += (names_list.empty() ? "" : ", ") + n;
      throw Error("unknown parameter '" + name + "'" + (context.empty() ? "" : " in " + context) +
                  (names.empty()   ? std::string(" (this plugin takes no parameters)")
                   : near.empty() ? "; its parameters are " + names_list
                                  : "; did you mean '" + near.front() + "'?"));
    }
    std::string problem = check_value(*it, value);
    if (!problem.empty()) {
      throw Error("parameter '" + name + "'" + (context.empty() ? "" : " in " + context) + ": " + problem);
    }
    out[name] = value;
  }
  return ParameterValues(std::move(out), context);
}

}  // namespace manitrack
