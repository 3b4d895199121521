// Everything a plugin author includes.
#pragma once

#include "manitrack/sdk/archive.hpp"
#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/checks.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/options.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "manitrack/sdk/plugin.hpp"
#include "manitrack/sdk/register.hpp"
#include "manitrack/sdk/version.hpp"
