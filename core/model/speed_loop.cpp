// PI speed-loop design; see speed_loop.h.
#include "core/model/speed_loop.h"

#include <algorithm>
#include <cmath>

namespace aumer::model {

PiGains direct_synthesis_gains(const DriveTrainDerived& plant, double lambda_s, double sample_time_s) {
  const double kc =
      plant.plant_time_constant_s / (plant.plant_gain * (lambda_s + sample_time_s));  // eq. 4.65
  return {kc, kc * sample_time_s / plant.plant_time_constant_s};
}

FixedPointGains to_firmware_gains(const PiGains& gains, double supply_volts) {
  // volts per rad/s → duty counts per mrad/s, ×256 for the firmware's ÷ 256.
  const double scale = 255.0 / supply_volts / 1000.0 * 256.0;
  auto to_u8 = [](double v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); };
  return {to_u8(gains.kc * scale), to_u8(gains.ki * scale)};
}

}  // namespace aumer::model
