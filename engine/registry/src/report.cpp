// Text listings of a registry, shared by manitrack-plugins and error messages.
#include <sstream>

#include "manitrack/engine/registry.hpp"

namespace manitrack::engine {
namespace {

void write_parameters(std::ostringstream& out, const PluginInfo& p, const std::string& indent) {
  if (p.parameters.empty()) {
    out << indent << "(no parameters)\n";
    return;
  }
  std::size_t width = 0;
  for (const auto& s : p.parameters) width = std::max(width, s.name.size());
  for (const auto& s : p.parameters) {
    out << indent << s.name << std::string(width - s.name.size() + 2, ' ') << to_string(s.type) << " = "
        << (s.default_value.empty() ? "\"\"" : s.default_value);
    if (!s.choices.empty()) {
      out << "  {";
      for (std::size_t i = 0; i < s.choices.size(); ++i) out << (i ? ", " : "") << s.choices[i];
      out << "}";
    }
    if (!s.range.empty()) out << "  in " << s.range;
    out << "\n" << indent << "    " << s.doc << "\n";
  }
}

void write_plugin(std::ostringstream& out, const PluginInfo& p) {
  out << "  " << p.name << "  [" << to_string(p.kind) << "]  version " << p.version << "\n"
      << "    " << p.summary << "\n"
      << "    file: " << p.file << "\n"
      << "    parameters:\n";
  write_parameters(out, p, "      ");
}

}  // namespace

std::string PluginRegistry::describe(const std::string& name) const {
  const PluginInfo& p = info(name);
  std::ostringstream out;
  write_plugin(out, p);
  for (const auto& s : shadowed_) {
    if (s.name == name) out << "    shadows: " << s.file << " (version " << s.version << ", not used)\n";
  }
  return out.str();
}

std::string PluginRegistry::report() const {
  std::ostringstream out;
  out << "Plugins (" << plugins_.size() << "):\n";
  if (plugins_.empty()) out << "  none found\n";
  for (const auto& p : plugins_) write_plugin(out, p);
  if (!shadowed_.empty()) {
    out << "\nShadowed (same name found earlier in the search order, not used):\n";
    for (const auto& s : shadowed_) {
      out << "  " << s.name << " version " << s.version << "  " << s.file << "\n    shadowed by " << s.shadowed_by
          << "\n";
    }
  }
  if (!broken_.empty()) {
    out << "\nBroken libraries (" << broken_.size() << "):\n";
    for (const auto& b : broken_) out << "  " << b.file << "\n    " << b.reason << "\n";
  }
  out << "\nDirectories searched, in order:\n";
  for (std::size_t i = 0; i < directories_.size(); ++i) {
    const auto& d = directories_[i];
    out << "  " << i + 1 << ". " << d.path << "  (" << d.origin << ")  ";
    if (!d.refused.empty()) {
      out << "refused: " << d.refused << "\n";
    } else if (d.exists) {
      out << d.libraries << " lib*.so file" << (d.libraries == 1 ? "" : "s") << "\n";
    } else {
      out << "does not exist\n";
    }
  }
  return out.str();
}

}  // namespace manitrack::engine
