// The registration alone, compiled only into the MODULE (libnadaraya_watson.so); the
// class lives in nadaraya_watson_impl so tests can use it without the registry.
#include "manitrack/sdk/register.hpp"
#include "nadaraya_watson/nadaraya_watson.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::NadarayaWatson, Regressor, "nadaraya_watson", "1.1.0",
                          "Gaussian-kernel Nadaraya-Watson regression, NLopt-tuned LOO bandwidth")
