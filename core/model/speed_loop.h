// PI wheel-speed loop by direct synthesis (thesis §4.4, eqs. 4.56–4.67) and its fixed-point form for the
// firmware (gains as 8-bit integers, output ÷ 256).
#pragma once

#include <cstdint>

#include "core/model/drive_train.h"

namespace aumer::model {

struct PiGains {
  double kc;  // proportional, output units per (rad/s)
  double ki;  // integral, per sample
};

// eq. 4.65: k_c = T_p / (k_p·(λ + T_s)), k_i = k_c·T_s/T_i with T_i = T_p, the velocity sensor taken as a
// one-sample delay (eqs. 4.60–4.62). Output in volts per rad/s of error (the thesis' k_s·k_b = 1 here, since
// the firmware measures in rad/s directly).
PiGains direct_synthesis_gains(const DriveTrainDerived& plant, double lambda_s, double sample_time_s);

// The firmware's scale: error in mrad/s, output in PWM duty counts of ±255 for ±supply_volts, ×256.
struct FixedPointGains {
  std::uint8_t kc, ki;
};
FixedPointGains to_firmware_gains(const PiGains& gains, double supply_volts);

// The firmware defaults: λ = 0.2 s at T_s = 65.6 ms on the thesis plant.
inline constexpr double kDefaultLambdaS = 0.2;
inline constexpr double kControlPeriodS = 0.0656;

}  // namespace aumer::model
