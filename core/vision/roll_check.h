// The mount's roll beyond mount.roll_deg judged over several frames (pure computation; the engine feeds it).
// One frame's cross-tee reading depends on the pose it is taken at: on 150 level renders of each preset the
// widest was 0.31–0.93° (README), so a true roll a little over the limit passes on a lucky frame and a level
// camera is refused on an unlucky one. The median of the last few readings taken at different places is the
// figure to judge; readings from one place (a robot standing still, or frames a few centimetres apart) are
// one reading, their median, and that place's own median is judged too (a standing robot has no other).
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
  static constexpr std::size_t kWindow = 5;       // the places judged: the last five (and a place's frames)
  static constexpr std::size_t kMinReadings = 3;  // fewer give no median to judge by
  static constexpr double kSamePlaceM = 0.05;     // readings this close to the place's first are one place's
  // Refused from a median beyond the limit until it is back within this fraction of it: a roll near the limit
  // would otherwise refuse and clear every few frames (a review: 20 of each in 60 s at 1.0°).
  static constexpr double kClearFraction = 0.8;

  // A frame's PoseEstimate::roll_offset_rad with the camera at (x_m, y_m) by odometry; NaN (not measured)
  // is ignored. A place's reading is the median of its last frames' (sensor noise; a robot standing still
  // has one place).
  void add(double roll_offset_rad, double x_m, double y_m) {
    if (!std::isfinite(roll_offset_rad)) return;
    const bool same_place = places_ > 0 && std::hypot(x_m - place_x_m_, y_m - place_y_m_) < kSamePlaceM;
    if (!same_place) {
      latest_ = (latest_ + 1) % kWindow;
      places_ = std::min(places_ + 1, kWindow);
      place_x_m_ = x_m;
      place_y_m_ = y_m;
      here_count_ = 0;
    }
    here_[here_count_ % kWindow] = roll_offset_rad;
    ++here_count_;
    places_readings_[latest_] = *median_of(here_, std::min(here_count_, kWindow), 1);
  }
  std::size_t places() const { return places_; }
  // The median of the places' readings (the mean of the middle two for an even count); none below
  // kMinReadings places.
  std::optional<double> median_rad() const {
    std::array<double, kWindow> latest_first{};
    for (std::size_t k = 0; k < places_; ++k)
      latest_first[k] = places_readings_[(latest_ + kWindow - k) % kWindow];
    return median_of(latest_first, places_, kMinReadings);
  }
  // The median of the last frames' readings where the camera is now; none below kMinReadings frames.
  std::optional<double> here_median_rad() const {
    return median_of(here_, std::min(here_count_, kWindow), kMinReadings);
  }
  // Whether poses are refused: the places' median or the one here beyond `limit_rad`, and then until both
  // are within kClearFraction of it. `judged_rad` is the median that decided (the places' when both can).
  bool refuses(double limit_rad) {
    const double threshold = refusing_ ? kClearFraction * limit_rad : limit_rad;
    const auto places = median_rad(), here = here_median_rad();
    if (!places && !here)
      return refusing_;  // no median to judge by: a refusal is not cleared by a lack of evidence
    const bool by_places = places && std::abs(*places) > threshold;
    const bool by_here = here && std::abs(*here) > threshold;
    refusing_ = by_places || by_here;
    judged_by_places_ = by_places || (!by_here && places);
    judged_rad_ = judged_by_places_ && places ? *places : here ? *here : 0.0;
    return refusing_;
  }
  // Keeps only the place the camera is at (its frames, and a refusal in force): for a pose long lost, whose
  // older places may describe another camera (straightened on its bracket) that a standing robot could
  // never outvote.
  void forget_other_places() {
    if (places_ == 0) return;
    places_readings_[0] = places_readings_[latest_];
    latest_ = 0;
    places_ = 1;
  }
  double judged_rad() const { return judged_rad_; }
  bool judged_by_places() const { return judged_by_places_; }
  std::size_t frames_here() const { return std::min(here_count_, kWindow); }
  void clear() { *this = RollCheck{}; }

 private:
  // An insertion sort of five at most (std::sort over part of an array trips GCC 12's -Warray-bounds).
  static std::optional<double> median_of(std::array<double, kWindow> values, std::size_t count,
                                         std::size_t at_least) {
    if (count < at_least || count == 0) return std::nullopt;
    for (std::size_t i = 1; i < count; ++i)
      for (std::size_t j = i; j > 0 && values[j - 1] > values[j]; --j)
        std::swap(values[j - 1], values[j]);
    return count % 2 ? values[count / 2] : 0.5 * (values[count / 2 - 1] + values[count / 2]);
  }
  std::array<double, kWindow> places_readings_{}, here_{};
  std::size_t places_ = 0, latest_ = kWindow - 1;  // latest_: the slot of the place the camera is at
  std::size_t here_count_ = 0;                     // frames read at this place
  double place_x_m_ = 0, place_y_m_ = 0;
  double judged_rad_ = 0;
  bool refusing_ = false, judged_by_places_ = false;
};

}  // namespace aumer::vision
