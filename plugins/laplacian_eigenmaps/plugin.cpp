// Registration only; the class lives in laplacian_eigenmaps.{hpp,cpp} (also linked by tests).
#include "laplacian_eigenmaps/laplacian_eigenmaps.hpp"
#include "manitrack/sdk/register.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::LaplacianEigenmaps, Embedder, "laplacian_eigenmaps", "1.0.0",
                          "Laplacian Eigenmaps (Belkin & Niyogi 2003): heat-kernel kNN graph, sparse Spectra eigensolver")
