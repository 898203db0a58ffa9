// Vehicle dynamics, sensors, battery and body; see drive_train.h.
#include "core/model/drive_train.h"

#include <algorithm>
#include <cmath>

namespace aumer::model {

DriveTrainDerived derive(const DriveTrainParams& p) {
  DriveTrainDerived d{};
  const double N = p.gear_ratio, r = p.wheel_radius_m, b = p.half_wheelbase_m;
  d.mean_efficiency = p.max_efficiency / 2.0;  // eq. 4.49
  // J_0: the chassis as a uniform 360 × 420 mm plate of the mass not in the battery, m(w² + l²)/12, plus the
  // battery as a compact block at the centre (its own (w² + l²)/12 over a 150 × 65 mm footprint is
  // negligible). 16.8 kg of plate give 0.428 kg·m²; the battery adds 0.006 and the wheels at ±b 2·m_w·b² =
  // 0.021, in all 0.456 kg·m².
  const double plate_mass = p.mass_kg - p.battery_mass_kg - 2 * p.wheel_mass_kg;
  d.body_inertia =
      plate_mass * (p.chassis_width_m * p.chassis_width_m + p.chassis_length_m * p.chassis_length_m) / 12.0 +
      p.battery_mass_kg * (0.15 * 0.15 + 0.065 * 0.065) / 12.0 + 2 * p.wheel_mass_kg * b * b;
  d.wheel_inertia = 0.5 * p.wheel_mass_kg * r * r;         // solid disc
  const double reflected_rotor = p.rotor_inertia * N * N;  // J_m/n² with n = 1/N
  d.m11 = p.mass_kg * r * r / 4 + d.body_inertia * r * r / (4 * b * b) + reflected_rotor +
          d.wheel_inertia;                                               // 4.30
  d.m12 = p.mass_kg * r * r / 4 - d.body_inertia * r * r / (4 * b * b);  // 4.31
  const double eta = d.mean_efficiency;
  d.f11 =
      N * N *
      (p.motor_damping + eta * p.torque_constant * p.back_emf_constant / p.winding_resistance_ohm);  // 4.32
  d.kv = eta * p.torque_constant * N / p.winding_resistance_ohm;                                     // 4.33
  d.plant_time_constant_s = d.m11 / d.f11;                                                           // 4.35
  d.plant_gain = d.kv / d.f11;                                                                       // 4.36
  // eq. 4.53 (n = 1/N): β = N²... the damping that makes e_max give φ̇_max at steady state.
  d.beta = (d.kv * p.max_voltage / p.identified_max_speed_radps -
            N * N * eta * p.torque_constant * p.back_emf_constant / p.winding_resistance_ohm) /
           (N * N * p.motor_damping);
  d.friction_torque = (d.beta - 1.0) * p.motor_damping * N * N * p.identified_max_speed_radps;  // eq. 4.50
  d.friction_voltage = d.friction_torque / d.kv;                                                // eq. 4.55
  d.counts_per_wheel_rev = p.encoder_counts_per_motor_rev * N;
  d.metres_per_count = 2.0 * M_PI * r / d.counts_per_wheel_rev;  // eq. 4.40 with n = 1/N
  return d;
}

DriveTrain::DriveTrain(const DriveTrainParams& params) : params_(params), derived_(derive(params)) {}

void DriveTrain::step(double dt_s, double left_volts, double right_volts, bool left_enabled,
                      bool right_enabled) {
  const DriveTrainParams& p = params_;
  const DriveTrainDerived& d = derived_;
  const double N = p.gear_ratio;
  const double volts[2] = {left_volts, right_volts};
  const bool enabled[2] = {left_enabled, right_enabled};
  // Generalised forces without friction (eq. 4.28): with the driver on, the armature current follows
  // eq. 4.25; with it off the winding is open and only the mechanical damping remains.
  double force[2];
  for (int i = 0; i < 2; ++i) {
    if (enabled[i]) {
      current_[i] = (volts[i] - p.back_emf_constant * N * speed_[i]) / p.winding_resistance_ohm;
      force[i] =
          d.mean_efficiency * p.torque_constant * N * current_[i] - N * N * p.motor_damping * speed_[i];
    } else {
      current_[i] = 0.0;
      force[i] = -N * N * p.motor_damping * speed_[i];
    }
  }
  // Coulomb friction: opposes motion; at rest it holds the wheel up to τ_f (stiction). The coupling m12 is
  // small against m11 (§4.3.4), so stiction is decided per channel on its own force.
  double friction[2];
  for (int i = 0; i < 2; ++i) {
    if (std::abs(speed_[i]) > 1e-6)
      friction[i] = -std::copysign(d.friction_torque, speed_[i]);
    else
      friction[i] = -std::clamp(force[i], -d.friction_torque, d.friction_torque);
  }
  // M·φ̈ = Q: solve the symmetric 2 × 2 system.
  const double q0 = force[0] + friction[0], q1 = force[1] + friction[1];
  const double det = d.m11 * d.m11 - d.m12 * d.m12;
  const double acc[2] = {(d.m11 * q0 - d.m12 * q1) / det, (d.m11 * q1 - d.m12 * q0) / det};
  for (int i = 0; i < 2; ++i) {
    const double before = speed_[i];
    double after = before + acc[i] * dt_s;
    // Friction cannot reverse the motion within a step: stop at zero instead.
    if (before != 0.0 && (after > 0) != (before > 0) && std::abs(force[i]) <= d.friction_torque) after = 0.0;
    if (before == 0.0 && std::abs(force[i]) <= d.friction_torque && std::abs(acc[i]) * dt_s < 1e-4)
      after = 0.0;
    speed_[i] = after;
    angle_[i] += 0.5 * (before + after) * dt_s;
  }
}

double Battery::open_circuit() const {
  return params_.empty_open_circuit_v +
         (params_.full_open_circuit_v - params_.empty_open_circuit_v) * charge_;
}

void Battery::set_state_of_charge(double charge) {
  charge_ = std::clamp(charge, 0.0, 1.0);
  voltage_ = open_circuit();
}

void Battery::step(double dt_s, double motor_current_a) {
  const double ocv = open_circuit();
  // Constant-power base load: I = P/V, solved with V = OCV − R·I (one fixed-point pass is enough).
  double current = params_.base_load_w / std::max(ocv, 1.0) + std::max(0.0, motor_current_a);
  current = params_.base_load_w / std::max(ocv - params_.internal_resistance_ohm * current, 1.0) +
            std::max(0.0, motor_current_a);
  voltage_ = ocv - params_.internal_resistance_ohm * current;
  charge_ = std::max(0.0, charge_ - current * dt_s / (params_.capacity_ah * 3600.0));
}

VehicleBody::VehicleBody(const DriveTrainParams& params, const OdometryErrors& errors)
    : left_radius_(params.wheel_radius_m * errors.left_radius_scale),
      right_radius_(params.wheel_radius_m * errors.right_radius_scale),
      half_wheelbase_(params.half_wheelbase_m * errors.wheelbase_scale),
      slip_stddev_(errors.slip_fraction_stddev),
      rng_(errors.seed) {}

void VehicleBody::set_pose(double x_m, double y_m, double heading_rad) {
  x_ = x_m;
  y_ = y_m;
  heading_ = heading_rad;
}

void VehicleBody::step(double left_delta_rad, double right_delta_rad) {
  double left = left_radius_ * left_delta_rad, right = right_radius_ * right_delta_rad;
  if (slip_stddev_ > 0) {
    std::normal_distribution<double> slip(0.0, slip_stddev_);
    left *= 1.0 - std::abs(slip(rng_));
    right *= 1.0 - std::abs(slip(rng_));
  }
  const double travel = 0.5 * (left + right);
  const double turn = (right - left) / (2.0 * half_wheelbase_);
  // Exact arc over the step (eqs. 4.81–4.83 in the Y_w-referenced heading).
  const double mid = heading_ + 0.5 * turn;
  x_ += -travel * std::sin(mid);
  y_ += travel * std::cos(mid);
  heading_ = std::remainder(heading_ + turn, 2.0 * M_PI);
  distance_ += std::abs(travel);
}

}  // namespace aumer::model
