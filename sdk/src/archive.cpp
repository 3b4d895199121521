#include "manitrack/sdk/archive.hpp"

#include "manitrack/sdk/error.hpp"

namespace manitrack {
namespace {

const char* type_name(const StateArchive::Value& v) {
  switch (v.index()) {
    case 0: return "integer";
    case 1: return "real";
    case 2: return "string";
    case 3: return "matrix";
  }
  return "unknown";
}

template <class T>
const T& get_as(const StateArchive& ar, const std::string& key, const char* wanted) {
  auto it = ar.entries().find(key);
  if (it == ar.entries().end()) {
    throw Error("state of plugin '" + ar.plugin + "' has no entry '" + key +
                "' (the model file is corrupt or was written by another plugin version)");
  }
  if (const T* v = std::get_if<T>(&it->second)) return *v;
  throw Error("state of plugin '" + ar.plugin + "': entry '" + key + "' is a " +
              type_name(it->second) + ", expected a " + wanted);
}

}  // namespace

std::int64_t StateArchive::get_int(const std::string& key) const {
  return get_as<std::int64_t>(*this, key, "integer");
}
double StateArchive::get_real(const std::string& key) const { return get_as<double>(*this, key, "real"); }
const std::string& StateArchive::get_string(const std::string& key) const {
  return get_as<std::string>(*this, key, "string");
}
const Eigen::MatrixXd& StateArchive::get_matrix(const std::string& key) const {
  return get_as<Eigen::MatrixXd>(*this, key, "matrix");
}

void StateArchive::require_version(const std::string& name, int expected) const {
  if (plugin != name) {
    throw Error("state was written by plugin '" + plugin + "', cannot be loaded into '" + name + "'");
  }
  if (state_version != expected) {
    throw Error("state of plugin '" + name + "' has format version " + std::to_string(state_version) +
                ", this build reads version " + std::to_string(expected) + "; retrain the model");
  }
}

}  // namespace manitrack
