// Vehicle model (thesis §4.2–4.5): kinematics, identified parameters, Fig. 4.7, the PI design, sensors,
// battery and odometry error sources.
#include <gtest/gtest.h>

#include <cmath>

#include "core/model/drive_train.h"
#include "core/model/kinematics.h"
#include "core/model/pose.h"
#include "core/model/speed_loop.h"

namespace aumer::model {
namespace {

TEST(Pose, ReportedHeadingsLieInMinus180To180WithMinus180ReportedAs180) {
  EXPECT_EQ(reported_heading_deg(-M_PI), 180.0);
  EXPECT_EQ(reported_heading_deg(M_PI), 180.0);
  // what four decimals would print as -180.0000 is +180 too, and never above it
  EXPECT_EQ(reported_heading_deg(-M_PI + 1e-7), 180.0);
  EXPECT_NEAR(reported_heading_deg(-M_PI + 1e-5), -179.99943, 1e-5);
  // everything else is the heading in degrees, wrapped
  EXPECT_EQ(reported_heading_deg(0.5), 0.5 * (180.0 / M_PI));
  EXPECT_EQ(reported_heading_deg(-0.25), -0.25 * (180.0 / M_PI));
  EXPECT_NEAR(reported_heading_deg(1.5 * M_PI), -90.0, 1e-12);
}

TEST(Kinematics, ForwardAndInverseAreInverses) {
  const DriveGeometry g;
  const WheelSpeeds w{1.2, 2.0};
  const BodyVelocity b = forward_kinematics(g, w);
  EXPECT_NEAR(b.v_mps, 0.088 * 1.6, 1e-12);                       // eq. 4.10
  EXPECT_NEAR(b.omega_radps, 0.088 * 0.8 / (2 * 0.2064), 1e-12);  // eq. 4.4
  const WheelSpeeds back = inverse_kinematics(g, b);
  EXPECT_NEAR(back.left_radps, 1.2, 1e-12);
  EXPECT_NEAR(back.right_radps, 2.0, 1e-12);
  EXPECT_GT(curvature(b), 0.0);  // right wheel faster: turning left, positive curvature
}

TEST(Kinematics, ScalingKeepsCurvatureAndWheelLimits) {
  const DriveGeometry g;
  const BodyVelocity desired{0.25, 0.8};  // outer wheel would need (0.25 + 0.165)/0.088 = 4.7 rad/s
  double sigma = 0;
  const BodyVelocity scaled = scale_to_wheel_limits(g, desired, &sigma);
  EXPECT_GT(sigma, 1.0);
  EXPECT_NEAR(curvature(scaled), curvature(desired), 1e-12);
  const WheelSpeeds w = inverse_kinematics(g, scaled);
  EXPECT_NEAR(std::max(std::abs(w.left_radps), std::abs(w.right_radps)), g.max_wheel_speed_radps, 1e-12);
  const BodyVelocity slow{0.1, 0.1};
  EXPECT_EQ(scale_to_wheel_limits(g, slow).v_mps, 0.1);  // σ = 1: untouched
}

TEST(DriveTrain, IdentifiedParametersMatchTheThesis) {
  // §4.3.4: β = 3.97, τ_f = 0.134 N·m, e_f = 0.597 V from eqs. 4.50, 4.53, 4.55 with η̄ = 23 %.
  const DriveTrainDerived d = derive(DriveTrainParams{});
  EXPECT_NEAR(d.mean_efficiency, 0.23, 1e-12);
  EXPECT_NEAR(d.beta, 3.97, 0.02);
  EXPECT_NEAR(d.friction_torque, 0.134, 0.002);
  EXPECT_NEAR(d.friction_voltage, 0.597, 0.006);
  EXPECT_NEAR(d.counts_per_wheel_rev, 33536.0, 1e-9);  // PROTOCOL.md
  EXPECT_NEAR(d.metres_per_count * 1e6, 16.49, 0.01);  // §3.2.5 quotes 16.6 µm for a 559.2 mm circumference
  // J_0 of the 20 kg, 360 × 420 mm chassis: between a point mass and a uniform plate of the whole mass.
  EXPECT_GT(d.body_inertia, 0.35);
  EXPECT_LT(d.body_inertia, 20.0 * (0.36 * 0.36 + 0.42 * 0.42) / 12.0);
}

TEST(DriveTrain, OpenLoopStepReproducesFigure4_7) {
  // GIVEN 12 V on the left wheel and 0 V on the right, loops open (§4.3.4)
  DriveTrain drive;
  const double dt = 0.001;
  double settled_at = -1;
  std::vector<double> left;
  for (int k = 0; k < 2000; ++k) {
    drive.step(dt, 12.0, 0.0);
    left.push_back(drive.left_speed_radps());
  }
  // THEN the left wheel settles near 2.94 rad/s within about 0.5 s (2 % band), the right one stays put
  const double final_speed = left.back();
  EXPECT_NEAR(final_speed, 2.94, 0.02);
  for (size_t k = left.size(); k-- > 0;)
    if (std::abs(left[k] - final_speed) > 0.02 * final_speed) {
      settled_at = (k + 1) * dt;
      break;
    }
  EXPECT_GT(settled_at, 0.25);
  EXPECT_LT(settled_at, 0.55);
  EXPECT_NEAR(drive.right_speed_radps(), 0.0, 0.05);
  RecordProperty("fig_4_7_steady_radps", std::to_string(final_speed));
  RecordProperty("fig_4_7_settling_s", std::to_string(settled_at));
}

TEST(DriveTrain, StaticFrictionHoldsBelowItsVoltageDrop) {
  DriveTrain drive;
  for (int k = 0; k < 1000; ++k)
    drive.step(0.001, 0.5, -0.5);  // below e_f = 0.597 V
  EXPECT_EQ(drive.left_speed_radps(), 0.0);
  EXPECT_EQ(drive.right_speed_radps(), 0.0);
  for (int k = 0; k < 1000; ++k)
    drive.step(0.001, 3.0, -3.0);
  EXPECT_GT(drive.left_speed_radps(), 0.5);
  EXPECT_LT(drive.right_speed_radps(), -0.5);
  // Disabled drivers coast down (no back-emf braking): slower than a shorted winding.
  DriveTrain coasting = drive, braking = drive;
  for (int k = 0; k < 100; ++k) {
    coasting.step(0.001, 0, 0, false, false);
    braking.step(0.001, 0, 0, true, true);
  }
  EXPECT_GT(coasting.left_speed_radps(), braking.left_speed_radps());
}

TEST(SpeedLoop, DirectSynthesisGivesAFirstOrderLoopWithTimeConstantLambda) {
  // GIVEN the PI of eq. 4.65 for λ = 0.2 s at T_s = 65.6 ms, with the α_s = 0.45 sensor in the loop
  const DriveTrainDerived plant = derive(DriveTrainParams{});
  const double Ts = kControlPeriodS, lambda = kDefaultLambdaS;
  const PiGains gains = direct_synthesis_gains(plant, lambda, Ts);
  EXPECT_NEAR(gains.ki, gains.kc * Ts / plant.plant_time_constant_s, 1e-12);
  // WHEN a 1 rad/s step is applied (the plant simulated at 1 ms, the controller every T_s, eq. 4.67)
  DriveTrain drive;
  VelocitySensor sensor;
  double u = 0, previous_error = 0;
  std::vector<double> t, speed;
  double previous_angle = 0;
  for (int k = 0; k < 60; ++k) {
    const double measured_raw = (drive.left_angle_rad() - previous_angle) / Ts;
    previous_angle = drive.left_angle_rad();
    const double measured = sensor.update(measured_raw);
    const double error = 1.0 - measured;
    u = std::clamp(u + gains.kc * (error - previous_error) + gains.ki * error, -12.0, 12.0);
    previous_error = error;
    for (int j = 0; j < 66; ++j) {
      drive.step(Ts / 66, u, u);
      t.push_back(k * Ts + (j + 1) * Ts / 66);
      speed.push_back(drive.left_speed_radps());
    }
  }
  // THEN it reaches 1 rad/s without overshoot beyond 5 %, and the wheel's 63 % rise time is λ: the design
  // (eq. 4.58) puts the sensor's delay in the measured response G_d(z)·K(z), not in the wheel's G_d(z)
  const double final_speed = speed.back();
  EXPECT_NEAR(final_speed, 1.0, 0.02);
  double peak = 0, t63 = -1;
  for (size_t i = 0; i < speed.size(); ++i) {
    peak = std::max(peak, speed[i]);
    if (t63 < 0 && speed[i] >= 0.632 * final_speed) t63 = t[i];
  }
  EXPECT_LT(peak, 1.05);
  EXPECT_NEAR(t63, lambda, 0.5 * Ts);
  RecordProperty("speed_loop_t63_s", std::to_string(t63));
}

TEST(SpeedLoop, FirmwareGainsAreTheDesignInFixedPoint) {
  const PiGains gains = direct_synthesis_gains(derive(DriveTrainParams{}), kDefaultLambdaS, kControlPeriodS);
  const FixedPointGains fixed = to_firmware_gains(gains, 12.0);
  EXPECT_NEAR(fixed.kc, gains.kc * 255.0 / 12.0 / 1000.0 * 256.0, 0.5);
  EXPECT_GE(fixed.kc, 1);
  EXPECT_GE(fixed.ki, 1);
}

TEST(Sensors, VelocityLagAndEncoderQuantisation) {
  VelocitySensor sensor;
  double v = 0;
  for (int k = 0; k < 3; ++k)
    v = sensor.update(1.0);
  EXPECT_NEAR(v, 1.0 - std::pow(0.45, 3), 1e-12);      // eq. 4.46
  EXPECT_NEAR(0.45 / (1 - 0.45) * 65.6, 53.67, 0.01);  // eq. 4.47: τ_s = 53.6 ms
  EXPECT_EQ(encoder_counts(2 * M_PI, 33536.0), 33536);
  EXPECT_EQ(encoder_counts(-1e-9, 33536.0), -1);
}

TEST(Battery, LastsHalfAnHourOrMoreAt150WAndSagsUnderLoad) {
  Battery battery;
  double t = 0;
  battery.step(1.0, 0.0);
  const double rested = battery.voltage();
  battery.step(1.0, 6.0);  // both motors near stall
  EXPECT_LT(battery.voltage(), rested);
  while (battery.voltage() >= 11.3 && t < 7200) {
    battery.step(1.0, 0.0);  // §3.2.2: about 150 W in all
    t += 1.0;
  }
  EXPECT_GT(t, 30 * 60.0);
  EXPECT_LT(t, 45 * 60.0);
  RecordProperty("battery_minutes_to_empty", std::to_string(t / 60));
}

TEST(VehicleBody, UnequalWheelsMakeAStraightCommandCurve) {
  const DriveTrainParams params;
  OdometryErrors errors;
  errors.right_radius_scale = 1.002;
  VehicleBody body(params, errors);
  for (int k = 0; k < 1000; ++k)
    body.step(0.15, 0.15);  // 150 rad each: 13.2 m
  EXPECT_NEAR(body.distance_m(), 150 * 0.088 * 1.001, 1e-6);
  EXPECT_GT(body.heading_rad(), 0.0);  // bigger right wheel: drifts left
  EXPECT_LT(body.x_m(), 0.0);
}

}  // namespace
}  // namespace aumer::model
