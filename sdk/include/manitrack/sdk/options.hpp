// One declaration per option: a plugin (or an engine section) keeps its hyper-parameters in a
// plain struct whose member initialisers are the defaults, and declares each option once in an
// OptionTable -- name, member, one-line doc, and a range (numbers) or the value -> enum map
// (choices). Everything else follows from that table:
//   specs()       the ParameterSpec list the plugin's parameters() returns (defaults printed
//                 from a default-constructed struct, so they cannot drift from the code);
//   parse()       resolved ParameterValues -> struct (typed, range-checked, choices -> enums);
//   print()       struct -> name/value text (model files, reports), exact for reals;
//   validate()    a struct built in code checked against the same ranges.
//
//   struct Options { int k = 10; Metric metric = Metric::Euclidean; };
//   static const OptionTable<Options>& table() {
//     static const OptionTable<Options> t = OptionTable<Options>("my_plugin")
//         .integer("k", &Options::k, "neighbours per point", "[1, )")
//         .choice("metric", &Options::metric, {{"euclidean", Metric::Euclidean}, {"cosine", Metric::Cosine}},
//                 "distance between poses");
//     return t;
//   }
//   static std::vector<ParameterSpec> parameters() { return table().specs(); }
//   explicit MyPlugin(const ParameterValues& v) : options_(table().parse(v)) {}
//
// Choices become enums when the plugin is constructed, so no string is compared per call.
// Header-only (templates): nothing here crosses the plugin boundary but ParameterSpec.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack {

// Shortest decimal text that reads back as exactly `v` ("0.01", "1", "1e-05", "30"; %.17g at most).
inline std::string format_real(double v) {
  char buf[40];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  std::string text = buf;
  // %g writes an exponent once it reaches the precision: 30 is "3e+01" at precision 1. A whole
  // number is written out when that is not longer ("30", "100", "10000"; "1e+06" stays).
  if (text.find('e') != std::string::npos && std::fabs(v) < 1e17 && v == std::floor(v)) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    if (std::strlen(buf) <= text.size()) text = buf;
  }
  return text;
}

template <class Settings>
class OptionTable {
 public:
  // `owner` names the plugin or section in error messages ("nadaraya_watson", "[tracker]").
  explicit OptionTable(std::string owner) : owner_(std::move(owner)) {}

  // Any integer member (int, std::int64_t, std::uint64_t, ...); `range` as ParameterSpec::range.
  template <class Int>
  OptionTable&& integer(const char* name, Int Settings::*member, const char* doc, const char* range = "") && {
    static_assert(std::is_integral_v<Int> && !std::is_same_v<Int, bool>, "integer() needs an integer member");
    Entry e{{name, ParameterType::Int, std::to_string(defaults_.*member), doc, {}, range}, {}, {}};
    // Parsed in the member's own type, within the declared inclusive bounds where the range has
    // them: subsample = 4294967296 for an int is "expected an integer in [1, 2147483647]", never a
    // wrapped value.
    const Int lo = inclusive_bound<Int>(range, true), hi = inclusive_bound<Int>(range, false);
    e.read = [member, name = std::string(name), lo, hi](const ParameterValues& v, Settings& s) {
      s.*member = v.get_int_as<Int>(name, lo, hi);
    };
    e.print = [member](const Settings& s) { return std::to_string(s.*member); };
    entries_.push_back(std::move(e));
    return std::move(*this);
  }
  OptionTable&& real(const char* name, double Settings::*member, const char* doc, const char* range = "") && {
    Entry e{{name, ParameterType::Real, format_real(defaults_.*member), doc, {}, range}, {}, {}};
    e.read = [member, name = std::string(name)](const ParameterValues& v, Settings& s) { s.*member = v.get_real(name); };
    e.print = [member](const Settings& s) { return format_real(s.*member); };
    entries_.push_back(std::move(e));
    return std::move(*this);
  }
  OptionTable&& flag(const char* name, bool Settings::*member, const char* doc) && {
    Entry e{{name, ParameterType::Bool, defaults_.*member ? "true" : "false", doc, {}, ""}, {}, {}};
    e.read = [member, name = std::string(name)](const ParameterValues& v, Settings& s) { s.*member = v.get_bool(name); };
    e.print = [member](const Settings& s) { return std::string(s.*member ? "true" : "false"); };
    entries_.push_back(std::move(e));
    return std::move(*this);
  }
  // Free text (lists, names); the plugin parses it further.
  OptionTable&& text(const char* name, std::string Settings::*member, const char* doc) && {
    Entry e{{name, ParameterType::String, defaults_.*member, doc, {}, ""}, {}, {}};
    e.read = [member, name = std::string(name)](const ParameterValues& v, Settings& s) { s.*member = v.get_string(name); };
    e.print = [member](const Settings& s) { return s.*member; };
    entries_.push_back(std::move(e));
    return std::move(*this);
  }
  // A String parameter whose every value maps to an enum; the spec lists the values in this order.
  template <class Enum>
  OptionTable&& choice(const char* name, Enum Settings::*member, std::vector<std::pair<std::string, Enum>> values,
                       const char* doc) && {
    std::vector<std::string> names;
    for (const auto& nv : values) names.push_back(nv.first);
    Entry e{{name, ParameterType::String, name_of(values, defaults_.*member, name), doc, names, ""}, {}, {}};
    e.read = [member, values, name = std::string(name), owner = owner_](const ParameterValues& v, Settings& s) {
      const std::string text = v.get_string(name);
      for (const auto& nv : values) {
        if (nv.first == text) {
          s.*member = nv.second;
          return;
        }
      }
      std::string list;
      for (std::size_t i = 0; i < values.size(); ++i)
        list += (i == 0 ? "" : (i + 1 == values.size() ? " or " : ", ")) + values[i].first;
      throw Error(owner + ": " + name + " must be " + list + ", found '" + text + "'" +
                  (v.context().empty() ? std::string() : " in " + v.context()));
    };
    e.print = [member, values, name = std::string(name)](const Settings& s) { return name_of(values, s.*member, name); };
    entries_.push_back(std::move(e));
    return std::move(*this);
  }

  std::vector<ParameterSpec> specs() const {
    std::vector<ParameterSpec> out;
    for (const Entry& e : entries_) out.push_back(e.spec);
    return out;
  }

  // From values that hold every declared name (resolve_parameters fills defaults). Each value
  // is checked against its spec first (type, range, choices), so a plugin constructed directly
  // from hand-made values gets the same sentence as a config: "parameter 'k' in <context>:
  // expected a value in [1, ), found 0".
  Settings parse(const ParameterValues& values) const {
    Settings s;
    for (const Entry& e : entries_) {
      if (e.spec.type != ParameterType::String || e.spec.choices.empty()) check(e.spec, values.get_string(e.spec.name), values.context());
      e.read(values, s);
    }
    return s;
  }

  // Every option as text, exactly (reals in the shortest form that reads back bit for bit).
  std::map<std::string, std::string> print(const Settings& s) const {
    std::map<std::string, std::string> out;
    for (const Entry& e : entries_) out[e.spec.name] = e.print(s);
    return out;
  }
  ParameterValues values(const Settings& s, const std::string& context) const { return ParameterValues(print(s), context); }

  // A struct built in code, checked against the declared ranges (the checks parse() makes).
  void validate(const Settings& s, const std::string& context) const {
    for (const Entry& e : entries_) check(e.spec, e.print(s), context);
  }

  const std::string& owner() const { return owner_; }

 private:
  struct Entry {
    ParameterSpec spec;
    std::function<void(const ParameterValues&, Settings&)> read;
    std::function<std::string(const Settings&)> print;
  };

  // The lower (upper) bound of an integer range "[a, b]" when it is inclusive and fits Int, else
  // the limit of Int (the range check proper is check_value's).
  template <class Int>
  static Int inclusive_bound(const std::string& range, bool lower) {
    const Int limit = lower ? std::numeric_limits<Int>::min() : std::numeric_limits<Int>::max();
    const auto comma = range.find(',');
    if (range.size() < 3 || comma == std::string::npos) return limit;
    if (lower ? range.front() != '[' : range.back() != ']') return limit;
    const std::string text = lower ? range.substr(1, comma - 1) : range.substr(comma + 1, range.size() - comma - 2);
    char* end = nullptr;
    const long long v = std::strtoll(text.c_str(), &end, 10);
    if (end == text.c_str()) return limit;
    if (std::is_unsigned_v<Int> && v < 0) return limit;
    if (static_cast<long double>(v) < static_cast<long double>(std::numeric_limits<Int>::min()) ||
        static_cast<long double>(v) > static_cast<long double>(std::numeric_limits<Int>::max()))
      return limit;
    return static_cast<Int>(v);
  }

  template <class Enum>
  static std::string name_of(const std::vector<std::pair<std::string, Enum>>& values, Enum e, const std::string& name) {
    for (const auto& nv : values)
      if (nv.second == e) return nv.first;
    throw Error("option '" + name + "': its value has no name among the declared choices");
  }

  static void check(const ParameterSpec& spec, const std::string& text, const std::string& context) {
    const std::string problem = check_value(spec, text);
    if (!problem.empty())
      throw Error("parameter '" + spec.name + "'" + (context.empty() ? "" : " in " + context) + ": " + problem);
  }

  std::string owner_;
  Settings defaults_{};
  std::vector<Entry> entries_;
};

}  // namespace manitrack
