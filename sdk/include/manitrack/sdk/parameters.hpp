// Declared plugin parameters and their resolved values.
#pragma once

#include <cstddef>
#include <limits>
#include <map>
#include <type_traits>
#include <string>
#include <vector>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/export.hpp"

namespace manitrack {

enum class ParameterType { Int, Real, Bool, String };

MANITRACK_SDK_API const char* to_string(ParameterType type);

// One parameter a plugin accepts. `default_value` is written as it would be in an
// INI file ("10", "0.5", "true", "scott"); `choices`, when not empty, lists every
// value a String parameter may take; `range`, when not empty, the interval an Int or
// Real parameter must lie in, in interval notation: "[1, 100000]", "(0, )" (> 0),
// "[0, 0.9]"; '[' ']' include the bound, '(' ')' exclude it, an empty side is unbounded.
// The engine checks it when a config is validated, before any data are read, and
// manitrack-plugins prints it. (Added in SDK ABI 3.)
struct ParameterSpec {
  std::string name;
  ParameterType type = ParameterType::Real;
  std::string default_value;
  std::string doc;  // one line: what it does and when to change it
  std::vector<std::string> choices;
  std::string range;
};

// Checks `value` against `spec` (type, choices, range); returns an empty string when it
// fits, else a sentence saying what was expected ("expected an integer, found '1.5'",
// "expected a value in [1, 100000], found 0").
MANITRACK_SDK_API std::string check_value(const ParameterSpec& spec, const std::string& value);

// Checks the `range` text of a spec (syntax, bounds of the parameter's type, lower <= upper);
// returns "" when it is usable, else what is wrong. The registry refuses a plugin that
// declares a bad range.
MANITRACK_SDK_API std::string check_range(const ParameterSpec& spec);

// Resolved parameters handed to a plugin factory: every declared parameter is present
// (the engine fills defaults and validates types before construction), so the typed
// getters only throw manitrack::Error on a name the plugin never declared.
class MANITRACK_SDK_API ParameterValues {
 public:
  ParameterValues() = default;
  explicit ParameterValues(std::map<std::string, std::string> values, std::string context = {});

  // `context` names where the values came from (e.g. "[nadaraya_watson] in paper.ini")
  // and is quoted by error messages.
  const std::string& context() const { return context_; }
  const std::map<std::string, std::string>& values() const { return values_; }

  bool has(const std::string& name) const;
  std::string get_string(const std::string& name) const;
  long long get_int(const std::string& name) const;
  // get_int range-checked in the type the value is stored in, and returned as that type:
  // an `int` parameter given 4294967297 is an error, never 1 (a narrowing cast would wrap it).
  // Throws manitrack::Error naming the parameter, the context and the accepted range.
  template <class T>
  T get_int_as(const std::string& name, T min = std::numeric_limits<T>::min(),
               T max = std::numeric_limits<T>::max()) const {
    static_assert(std::is_integral_v<T>, "get_int_as needs an integer type");
    const long long v = get_int(name);
    const bool below = std::is_signed_v<T> ? v < static_cast<long long>(min)
                                           : (v < 0 || static_cast<unsigned long long>(v) < static_cast<unsigned long long>(min));
    const bool above = std::is_signed_v<T> ? v > static_cast<long long>(max)
                                           : (v >= 0 && static_cast<unsigned long long>(v) > static_cast<unsigned long long>(max));
    if (below || above) {
      throw Error("parameter '" + name + "'" + (context().empty() ? "" : " in " + context()) +
                  ": expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], found " +
                  std::to_string(v));
    }
    return static_cast<T>(v);
  }
  double get_real(const std::string& name) const;
  bool get_bool(const std::string& name) const;

  void set(const std::string& name, const std::string& value) { values_[name] = value; }

 private:
  const std::string& raw(const std::string& name) const;
  std::map<std::string, std::string> values_;
  std::string context_;
};

// Levenshtein distance.
MANITRACK_SDK_API std::size_t edit_distance(const std::string& a, const std::string& b);

// Up to `max_count` entries of `candidates` nearest to `name` by edit distance, nearest
// first (ties in candidate order), leaving out those farther than max(2, name.size() / 2)
// edits: a suggestion that far off misleads more than it helps. Every "did you mean ...?" of
// the engine and of resolve_parameters comes from here. Distances are computed only up to that
// bound (a band of the edit-distance table, abandoned once a row exceeds it), so a long
// mistyped name (a pasted line, a fuzzer's input) costs little against short names.
MANITRACK_SDK_API std::vector<std::string> nearest_names(const std::string& name,
                                                         const std::vector<std::string>& candidates,
                                                         std::size_t max_count = 3);

// Fills defaults from `specs` into `given` and validates every value. Unknown names and
// bad values throw manitrack::Error naming the parameter, the context and the nearest
// declared name.
MANITRACK_SDK_API ParameterValues resolve_parameters(const std::vector<ParameterSpec>& specs,
                                                     const std::map<std::string, std::string>& given,
                                                     const std::string& context);

}  // namespace manitrack
