// The mount's roll beyond mount.roll_deg judged over several frames (pure computation; the engine feeds it).
// One frame's cross-tee reading depends on the pose it is taken at: on 150 level renders of each preset the
// widest was 0.31–0.93° (README), so a true roll a little over the limit passes on a lucky frame and a level
// camera is refused on an unlucky one. The median of the last few readings, taken at different poses while
// the robot drives, is the figure to judge.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <utility>

namespace aumer::vision {

class RollCheck {
 public:
  static constexpr std::size_t kWindow = 5;       // the readings judged: the last five
  static constexpr std::size_t kMinReadings = 3;  // fewer give no median to judge by

  // A frame's PoseEstimate::roll_offset_rad; NaN (not measured) is ignored.
  void add(double roll_offset_rad) {
    if (!std::isfinite(roll_offset_rad)) return;
    readings_[next_] = roll_offset_rad;
    next_ = (next_ + 1) % kWindow;
    count_ = std::min(count_ + 1, kWindow);
  }
  std::size_t readings() const { return count_; }
  // The median of the readings held (the mean of the middle two for an even count); none below kMinReadings.
  std::optional<double> median_rad() const {
    if (count_ < kMinReadings) return std::nullopt;
    // An insertion sort of five at most (std::sort over part of the array trips GCC 12's -Warray-bounds).
    std::array<double, kWindow> sorted = readings_;
    for (std::size_t i = 1; i < count_; ++i)
      for (std::size_t j = i; j > 0 && sorted[j - 1] > sorted[j]; --j)
        std::swap(sorted[j - 1], sorted[j]);
    return count_ % 2 ? sorted[count_ / 2] : 0.5 * (sorted[count_ / 2 - 1] + sorted[count_ / 2]);
  }
  bool exceeds(double limit_rad) const {
    const auto median = median_rad();
    return median && std::abs(*median) > limit_rad;
  }

 private:
  std::array<double, kWindow> readings_{};
  std::size_t count_ = 0, next_ = 0;
};

}  // namespace aumer::vision
