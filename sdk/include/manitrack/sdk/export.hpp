// Symbol visibility for the SDK library and for plugins.
#pragma once

#if defined(_WIN32)
#  define MANITRACK_SYMBOL_EXPORT __declspec(dllexport)
#  define MANITRACK_SYMBOL_IMPORT __declspec(dllimport)
#else
#  define MANITRACK_SYMBOL_EXPORT __attribute__((visibility("default")))
#  define MANITRACK_SYMBOL_IMPORT __attribute__((visibility("default")))
#endif

// MANITRACK_SDK_API marks what libmanitrack_sdk exports (typeinfo, key functions).
#if defined(MANITRACK_SDK_BUILDING)
#  define MANITRACK_SDK_API MANITRACK_SYMBOL_EXPORT
#else
#  define MANITRACK_SDK_API MANITRACK_SYMBOL_IMPORT
#endif
