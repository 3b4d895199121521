// Fitted state of a plugin as plain named data, so a trained model is stored and
// reloaded without refitting. The engine writes archives into the model file; a plugin
// only fills and reads one.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <variant>

#include <Eigen/Core>

#include "manitrack/sdk/export.hpp"

namespace manitrack {

// A versioned bag of named values. Matrices are stored bit-exactly (the engine writes
// raw IEEE doubles), so predictions after save/load equal those before.
//
// Versioning: each plugin writes `state_version` (its own counter, bumped when the
// meaning of its entries changes) and checks it on load with `require_version`.
class MANITRACK_SDK_API StateArchive {
 public:
  using Value = std::variant<std::int64_t, double, std::string, Eigen::MatrixXd>;

  std::string plugin;      // name of the plugin that wrote it
  int state_version = 0;   // the plugin's own state format version

  void put(const std::string& key, std::int64_t v) { entries_[key] = v; }
  void put(const std::string& key, int v) { entries_[key] = static_cast<std::int64_t>(v); }
  void put(const std::string& key, double v) { entries_[key] = v; }
  void put(const std::string& key, const std::string& v) { entries_[key] = v; }
  void put(const std::string& key, const char* v) { entries_[key] = std::string(v); }
  void put(const std::string& key, const Eigen::MatrixXd& v) { entries_[key] = v; }

  bool has(const std::string& key) const { return entries_.count(key) != 0; }
  // Each getter throws manitrack::Error naming the plugin and key when the key is
  // missing or holds another type.
  std::int64_t get_int(const std::string& key) const;
  double get_real(const std::string& key) const;
  const std::string& get_string(const std::string& key) const;
  const Eigen::MatrixXd& get_matrix(const std::string& key) const;

  // Throws unless `state_version == expected` and `plugin == name`.
  void require_version(const std::string& name, int expected) const;

  const std::map<std::string, Value>& entries() const { return entries_; }
  std::map<std::string, Value>& entries() { return entries_; }

 private:
  std::map<std::string, Value> entries_;
};

}  // namespace manitrack
