// Registration only; the class lives in gaussian_kde.{hpp,cpp} (also linked by tests).
#include "gaussian_kde/gaussian_kde.hpp"
#include "manitrack/sdk/register.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::GaussianKde, Prior, "gaussian_kde", "1.0.0",
                          "Gaussian kernel density estimate (Scott/Silverman/LOO bandwidth; exact, truncated or grid)")
