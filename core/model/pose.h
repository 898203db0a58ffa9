// The vehicle's pose on the floor, one type for every room (CONVENTIONS.md): the axle midpoint in the
// corridor frame F_w (x right, y along the runners) and the heading, counter-clockwise from Y_w.
#pragma once

#include <algorithm>
#include <cmath>

namespace aumer::model {

struct VehiclePose {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;
};

// A heading in degrees in CONVENTIONS.md's range (−180°, 180°], as reported: −180° is the same heading as
// +180°, and so is anything within 0.00005° of it, which four decimals would print as −180.0000.
inline double reported_heading_deg(double heading_rad) {
  const double deg = std::remainder(heading_rad * (180.0 / M_PI), 360.0);
  return deg <= -179.99995 ? std::min(deg + 360.0, 180.0) : deg;
}

// A heading given in degrees within [−180°, 180°] (a command-line option) as reported: as given, except −180°
// as 180°. No trip through radians, which would change the last bit of many values (30 → 29.999999999999996)
// and so break an exact comparison with the value asked for.
inline double reported_heading_deg_as_given(double heading_deg) {
  return heading_deg == -180.0 ? 180.0 : heading_deg;
}

}  // namespace aumer::model
