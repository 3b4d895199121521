// Registration only; the class lives in motion_field.{hpp,cpp} (also linked by tests).
#include "manitrack/sdk/register.hpp"
#include "motion_field/motion_field.hpp"

MANITRACK_REGISTER_PLUGIN(manitrack::plugins::MotionField, Dynamics, "motion_field", "1.0.0",
                          "Learned latent dynamics: x_t = x_{t-1} + v(x_{t-1}) + noise, v regressed on training steps")
