// Registration only; the class lives in random_walk.{hpp,cpp} (also linked by tests).
#include "manitrack/sdk/register.hpp"
#include "random_walk/random_walk.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::RandomWalk, Dynamics, "random_walk", "1.1.0",
                          "Random-walk latent dynamics N(x_{t-1}, Sigma_x), Sigma_x from the training embedding")
