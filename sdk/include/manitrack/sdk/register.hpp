// One-line plugin registration.
//
//   class NadarayaWatson final : public manitrack::Regressor {
//    public:
//     static std::vector<manitrack::ParameterSpec> parameters();
//     explicit NadarayaWatson(const manitrack::ParameterValues& values);
//     ...
//   };
//   MANITRACK_REGISTER_PLUGIN(NadarayaWatson, Regressor, "nadaraya_watson", "1.0.0",
//                             "Gaussian-kernel Nadaraya-Watson regression")
//
// A plugin library holds exactly one plugin. The macro exports two plain C symbols that
// the engine resolves with Boost.DLL:
//   int manitrack_plugin_abi_version()                       -- checked first, alone;
//   const manitrack::PluginDescriptor* manitrack_plugin_descriptor()  -- only if it matches.
#pragma once

#include <memory>
#include <type_traits>

#include "manitrack/sdk/export.hpp"
#include "manitrack/sdk/plugin.hpp"
#include "manitrack/sdk/version.hpp"

#define MANITRACK_REGISTER_PLUGIN(CLASS, KIND, NAME, VERSION, SUMMARY)                       \
  static_assert(std::is_base_of<::manitrack::KIND, CLASS>::value,                            \
                #CLASS " must derive from manitrack::" #KIND);                               \
  extern "C" MANITRACK_SYMBOL_EXPORT int manitrack_plugin_abi_version() {                     \
    return MANITRACK_SDK_ABI_VERSION;                                                        \
  }                                                                                          \
  extern "C" MANITRACK_SYMBOL_EXPORT const ::manitrack::PluginDescriptor*                    \
  manitrack_plugin_descriptor() {                                                            \
    static const ::manitrack::PluginDescriptor descriptor{                                   \
        NAME,                                                                                \
        ::manitrack::PluginKind::KIND,                                                       \
        VERSION,                                                                             \
        SUMMARY,                                                                             \
        +[]() { return CLASS::parameters(); },                                               \
        +[](const ::manitrack::ParameterValues& values) -> std::unique_ptr<::manitrack::Plugin> { \
          return std::make_unique<CLASS>(values);                                            \
        }};                                                                                  \
    return &descriptor;                                                                      \
  }
