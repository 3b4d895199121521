// The registration alone, compiled only into the MODULE (librbf_regression.so); the
// class lives in rbf_regression_impl so tests can use it without the registry.
#include "manitrack/sdk/register.hpp"
#include "rbf_regression/rbf_regression.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::RbfRegression, Regressor, "rbf_regression", "1.0.0",
                          "Gaussian RBF ridge regression, width and ridge tuned by NLopt on held-out error")
