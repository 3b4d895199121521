// SDK version and the ABI version checked by the engine before it touches a plugin.
#pragma once

// Bump MANITRACK_SDK_ABI_VERSION whenever a change to any SDK header changes the
// layout or vtable of a type that crosses the plugin boundary. The engine refuses a
// plugin whose `manitrack_plugin_abi_version()` differs, without calling anything else.
// 2: Regressor::fit_grouped / predict_grouped / group_count.
// 3 (SDK 0.3): ParameterSpec::range (declared ranges, checked up front, printed by manitrack-plugins);
//    Regressor::predict_group_sums.
// 4 (SDK 0.4): capabilities (capabilities.hpp: ReportsFit, SharedBandwidth, queried by the engine
//    instead of reading plugin parameter names or state keys); header-only OptionTable (options.hpp)
//    and input checks (checks.hpp).
#define MANITRACK_SDK_ABI_VERSION 4

#define MANITRACK_SDK_VERSION_MAJOR 0
#define MANITRACK_SDK_VERSION_MINOR 4
#define MANITRACK_SDK_VERSION_PATCH 1
#define MANITRACK_SDK_VERSION_STRING "0.4.1"
