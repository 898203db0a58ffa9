// Vehicle dynamics of thesis §4.3 (Lagrange's equations, eqs. 4.15–4.38) with the identified efficiency and
// friction (eqs. 4.48–4.55), the velocity-sensor lag (eq. 4.46), encoder quantisation (eq. 4.40), a sealed
// lead-acid battery (§3.2.2, §3.4) and the odometry error sources the thesis blames for drift (§2.2.1,
// §7.3.1).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace aumer::model {

// Tables 4.1–4.3 and the identification of §4.3.
struct DriveTrainParams {
  double mass_kg = 20.0;                 // m_0
  double wheel_mass_kg = 0.25;           // m_w
  double wheel_radius_m = 0.088;         // r
  double half_wheelbase_m = 0.2064;      // b
  double gear_ratio = 65.5;              // the thesis' n = 1/65.5
  double rotor_inertia = 7.06e-6;        // J_m, N·m·s²
  double motor_damping = 3.54e-6;        // b_m, N·m·s/rad
  double torque_constant = 0.0582;       // k_t, N·m/A
  double back_emf_constant = 0.0582;     // k_e, V·s/rad
  double winding_resistance_ohm = 3.91;  // R_t
  double max_voltage = 12.0;             // e_max
  double max_efficiency = 0.46;          // η_max (GM9236 sheet); the model uses η̄ = η_max/2 (eq. 4.49)
  double identified_max_speed_radps = 2.94;  // φ̇_max measured at e_max (§4.3.4)
  // Chassis for J_0, which the thesis does not give: 360 × 420 mm, 20 kg, battery low and central.
  double chassis_width_m = 0.36;
  double chassis_length_m = 0.42;
  double battery_mass_kg = 2.7;            // a 12 V 7.2 Ah SLA block, at the centre
  int encoder_counts_per_motor_rev = 512;  // C_e
};

struct DriveTrainDerived {
  double mean_efficiency;        // η̄, eq. 4.49
  double body_inertia;           // J_0, kg·m² (estimated; see drive_train.cpp)
  double wheel_inertia;          // J_w
  double m11, m12;               // eqs. 4.30–4.31
  double f11;                    // eq. 4.32 with η̄ (the friction is kept as a torque, not folded into β)
  double kv;                     // eq. 4.33, N·m/V at the wheel
  double plant_time_constant_s;  // T_p, eq. 4.35
  double plant_gain;             // k_p, eq. 4.36, (rad/s)/V
  double beta;                   // eq. 4.53
  double friction_torque;        // τ_f, eq. 4.50, N·m
  double friction_voltage;       // e_f, eq. 4.55, V
  double counts_per_wheel_rev;   // C_e / n
  double metres_per_count;       // C_m, eq. 4.40
};

DriveTrainDerived derive(const DriveTrainParams& p);

// The two coupled wheel channels, eq. 4.29 with Coulomb friction: M·φ̈ + F_d·φ̇ = K_v·e − τ_f·sgn(φ̇).
// A disabled driver leaves its motor open-circuit (no current, no back-emf braking): it coasts.
class DriveTrain {
 public:
  explicit DriveTrain(const DriveTrainParams& params = {});
  const DriveTrainParams& params() const { return params_; }
  const DriveTrainDerived& derived() const { return derived_; }

  // Advances by dt_s with armature voltages (positive drives forward) and driver enables.
  void step(double dt_s, double left_volts, double right_volts, bool left_enabled = true,
            bool right_enabled = true);

  double left_speed_radps() const { return speed_[0]; }
  double right_speed_radps() const { return speed_[1]; }
  double left_angle_rad() const { return angle_[0]; }
  double right_angle_rad() const { return angle_[1]; }
  // Armature currents of the last step (A), for the battery load.
  double left_current_a() const { return current_[0]; }
  double right_current_a() const { return current_[1]; }

 private:
  DriveTrainParams params_;
  DriveTrainDerived derived_;
  double speed_[2] = {0, 0}, angle_[2] = {0, 0}, current_[2] = {0, 0};
};

// Quadrature encoder on the motor shaft: counts since power-up, floor-quantised (eq. 4.40), modulo 2^32 as
// the board's 32-bit counter (a double beyond the int32 range converted directly is undefined).
inline std::int32_t encoder_counts(double wheel_angle_rad, double counts_per_wheel_rev) {
  const double counts = std::floor(wheel_angle_rad * counts_per_wheel_rev / (2.0 * 3.14159265358979323846));
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::int64_t>(counts)));
}

// First-order velocity-sensor lag, eq. 4.46: φ̇'_k = α_s·φ̇'_{k−1} + (1 − α_s)·φ̇_k, with α_s = τ_s/(τ_s + T_s).
struct VelocitySensor {
  double alpha = 0.45;  // τ_s = 53.6 ms at T_s = 65.6 ms (eq. 4.47)
  double value = 0.0;
  double update(double measured) { return value = alpha * value + (1.0 - alpha) * measured; }
};

// A 12 V sealed lead-acid battery: open-circuit voltage linear in the state of charge, internal resistance,
// constant-power base load (the onboard computer, §3.2.2: about 150 W in all, 30–45 min) plus the motors.
struct BatteryParams {
  double capacity_ah = 7.2;
  double full_open_circuit_v = 12.8;
  double empty_open_circuit_v = 11.6;
  double internal_resistance_ohm = 0.03;
  double base_load_w = 150.0;
  double initial_charge = 1.0;  // state of charge, 0–1
};

class Battery {
 public:
  explicit Battery(const BatteryParams& params = {}) : params_(params), charge_(params.initial_charge) {}
  // Terminal voltage under the present load.
  double voltage() const { return voltage_; }
  double state_of_charge() const { return charge_; }
  // Discharges for dt_s with the motors drawing `motor_current_a` on top of the base load.
  void step(double dt_s, double motor_current_a);
  void set_state_of_charge(double charge);

 private:
  double open_circuit() const;
  BatteryParams params_;
  double charge_;
  double voltage_ = 12.4;
};

// Odometry error sources (§2.2.1, §7.3.1): what makes the true motion differ from the nominal model.
struct OdometryErrors {
  double left_radius_scale = 1.0;  // true radius / nominal
  double right_radius_scale = 1.0;
  double wheelbase_scale = 1.0;       // true wheelbase / nominal
  double slip_fraction_stddev = 0.0;  // random loss of each step's wheel travel (floor, carpet joints)
  double encoder_noise_counts = 0.0;  // standard deviation of read jitter (electrical noise, edge timing)
  std::uint64_t seed = 1;
};

// The vehicle on the floor: integrates the true pose from the wheel angles through the true (erroneous)
// geometry. x right, y forward along the corridor, heading CCW from Y_w.
class VehicleBody {
 public:
  VehicleBody(const DriveTrainParams& params, const OdometryErrors& errors);
  void set_pose(double x_m, double y_m, double heading_rad);
  // Advances with the wheels' angle increments over one step.
  void step(double left_delta_rad, double right_delta_rad);
  double x_m() const { return x_; }
  double y_m() const { return y_; }
  double heading_rad() const { return heading_; }
  double distance_m() const { return distance_; }

 private:
  double left_radius_, right_radius_, half_wheelbase_;
  double slip_stddev_;
  std::mt19937_64 rng_;
  double x_ = 0, y_ = 0, heading_ = 0, distance_ = 0;
};

}  // namespace aumer::model
