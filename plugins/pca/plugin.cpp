// Registration only; the class lives in pca.{hpp,cpp} (also linked by tests).
#include "pca/pca.hpp"
#include "manitrack/sdk/register.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::Pca, Embedder, "pca", "1.0.0",
                          "Principal component analysis: linear embedding with out-of-sample transform")
