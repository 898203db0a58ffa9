// Pose tracking (thesis §6.6): the Cardinal-spline steering law (eqs. 6.69–6.82) with a guard against the
// looping splines of §7.4 / Fig. 7.9, and pure pursuit as the peer baseline. Pure functions of the pose.
#pragma once

#include "core/model/pose.h"

#include <Eigen/Core>

namespace aumer::control {

using TrackerPose = model::VehiclePose;

// The Hermite form of the Cardinal spline from the vehicle to the look-ahead target on the desired line:
// S(0) = p0, S(1) = p1, S'(0) = T0 = s·t0, S'(1) = T1 = s·t1 (eqs. 6.72, 6.77, 6.78 with s a tangent length,
// CONVENTIONS.md), t0 along the current heading, t1 along the desired one.
struct CardinalSpline {
  Eigen::Vector2d p0, p1, T0, T1;
  Eigen::Vector2d position(double u) const;
  Eigen::Vector2d first_derivative(double u) const;
  Eigen::Vector2d second_derivative(double u) const;
  double curvature(double u) const;  // eq. 6.80, positive turns left (counter-clockwise)
};

CardinalSpline make_tracking_spline(const TrackerPose& pose, double lateral_target_m, double lookahead_m,
                                    double tension_m, double desired_heading_rad = 0.0);

struct SteeringCommand {
  double curvature_per_m = 0.0;    // κ(0), positive left
  bool spline_degenerate = false;  // the spline looped or ran backwards: the fallback was used
};

// eq. 6.82 takes ω = κ(0)·v. When the spline runs backwards at some u (it loops back on itself, the case of
// Fig. 7.9, where κ(0) takes the wrong sign), the pure-pursuit arc to the same target is used instead.
SteeringCommand cardinal_spline_steering(const TrackerPose& pose, double lateral_target_m, double lookahead_m,
                                         double tension_m);

// aumer's damping rule. Linearised on the line (lateral error e, heading error θ, tangent length s,
// look-ahead L), the spline's κ(0) = (6e − (6L − 2s)·θ)/s² makes the loop second order in distance with ω_n =
// √6/s and ζ = (3L − s)/(√6·s) (README, "Pose tracking"): at the thesis' L = 1.2 m, ζ is 0.56, 0.36 and 0.23
// for s = 1.524, 1.905 and 2.286 m, and the heading term changes sign (the loop of Fig. 7.9) for s > 3L.
// Tension and look-ahead chosen independently are the instability §7.4 names; so the look-ahead the law uses
// is the operator's, raised where needed to L = s·(1 + √6·ζ_min)/3. Tension keeps its meaning (ω_n = √6/s:
// more tension, a smoother and slower approach), the loop never has less than ζ_min, and it never loops.
inline constexpr double kMinDamping = 0.75;
double linearised_damping(double lookahead_m, double tension_m);
double damped_lookahead_m(double lookahead_m, double tension_m, double min_damping = kMinDamping);

// The law as it ran (listing C.3): κ(0) of the same spline with no loop guard, its radius clamped to the
// listing's ±1024 in (`if (r(1) < -1024) radius = -1024; elseif (r(1) > 1024) radius = 1024;`). The clamp
// bounds the radius, not the curvature: |κ| never falls below 1/1024 in, and a straight spline (r = +Inf in
// MATLAB) turns at +1/1024 in, i.e. left in aumer's sign. The spline itself is the chapter's (§6.6: from the
// robot, tangent s·t, to the target on the line, κ at the robot): Homography.m's control points cannot be
// read from the OCR (`P_1` is never defined, `P2 = P1 − t(θ0)` is built from the robot's point, and the GUI's
// three parameters arrive as `Cx_desired, s_desired, Cy_desired`), so only the clamp is taken from the
// listing (review).
constexpr double kThesisMaxTurningRadius_m = 1024 * 0.0254;
SteeringCommand thesis_spline_steering(const TrackerPose& pose, double lateral_target_m, double lookahead_m,
                                       double tension_m);

// Pure pursuit (Coulter 1992): the arc through the look-ahead point on the desired line, κ = 2·x_v / d².
SteeringCommand pure_pursuit_steering(const TrackerPose& pose, double lateral_target_m, double lookahead_m);

}  // namespace aumer::control
