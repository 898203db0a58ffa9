// `aumer sim`: the closed loop camera → estimator → controller → motor board → physics, headless, in
// simulated time (deterministic for a seed, faster than real time). CONVENTIONS.md fixes the options and
// the output files. The pose tracker steers from the EKF (or, as the thesis did, from the last frame's pose).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <vector>

#include "app/commands.h"
#include "app/config.h"
#include "core/control/drive_command.h"
#include "core/control/navigator.h"
#include "core/control/pose_tracker.h"
#include "core/fusion/pose_filter.h"
#include "core/model/drive_train.h"
#include "core/model/kinematics.h"
#include "core/odometry/odometry.h"
#include "core/vision/ceiling_estimator.h"
#include "hal/camera.h"
#include "hal/sim_motor_board.h"

namespace aumer::app {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

double round_to(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

}  // namespace

int run_sim(const SimOptions& o) {
  const ConfigResult loaded = load_config(o.config_path);
  if (!loaded.config) {
    std::fprintf(stderr, "aumer sim: %s\n", loaded.error.c_str());
    return 2;
  }
  const AumerConfig& config = *loaded.config;
  control::Controller controller = control::Controller::kSpline;
  if (!control::parse_controller(o.controller, controller)) {
    std::fprintf(stderr, "aumer sim: --controller must be spline or pure-pursuit\n");
    return 2;
  }
  if (o.feedback != "ekf" && o.feedback != "vision") {
    std::fprintf(stderr, "aumer sim: --feedback must be ekf or vision\n");
    return 2;
  }
  if (!(o.tension_m > 0) || !(o.lookahead_m > 0)) {
    std::fprintf(stderr, "aumer sim: --tension and --lookahead must be positive\n");
    return 2;
  }
  if (!(o.distance_m > 0) || !(o.speed_mps > 0) || !(o.camera_rate_hz > 0) || o.latency_s < 0) {
    std::fprintf(
        stderr,
        "aumer sim: --distance, --speed and --camera-rate must be positive, --latency not negative\n");
    return 2;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  std::ofstream trajectory(std::filesystem::path(o.out_dir) / "trajectory.csv");
  if (ec || !trajectory) {
    std::fprintf(stderr, "aumer sim: cannot write to '%s'\n", o.out_dir.c_str());
    return 2;
  }
  const auto wall_start = std::chrono::steady_clock::now();

  // The plant: drive train behind the firmware, the body with its odometry error sources.
  const model::DriveTrainParams drive;
  model::OdometryErrors errors;
  errors.left_radius_scale = 1.0 - 0.5 * o.radius_error;
  errors.right_radius_scale = 1.0 + 0.5 * o.radius_error;
  errors.wheelbase_scale = 1.0 + o.wheelbase_error;
  errors.slip_fraction_stddev = o.slip;
  errors.seed = o.seed;
  hal::SimMotorBoard board(drive);
  board.port().set_encoder_noise(o.encoder_noise_counts, o.seed * 31 + 7);
  model::VehicleBody body(drive, errors);
  body.set_pose(o.start_lateral_m, 0.0, o.start_heading_deg / kRadToDeg);

  // The camera sees the ceiling from wherever the body is.
  const vision::CameraMount& mount = config.mount;
  if (o.camera != "realistic" && o.camera != "clean") {
    std::fprintf(stderr, "aumer sim: --camera must be realistic or clean\n");
    return 2;
  }
  sim::CeilingScene scene = o.camera == "clean" ? sim::CeilingScene{} : sim::CeilingScene::corridor();
  scene.runner_spacing_m = config.scene.runner_spacing_m;
  scene.ceiling_above_camera_m = config.scene.ceiling_above_camera_m;
  auto camera_pose = [&](std::uint64_t) {
    return hal::camera_pose_for_vehicle(body.x_m(), body.y_m(), body.heading_rad(), mount);
  };
  hal::SimCameraSettings camera_settings;
  camera_settings.rate_hz = o.camera_rate_hz;
  camera_settings.latency_s = o.latency_s;
  if (o.camera == "clean") {
    camera_settings.effects = sim::SensorEffects::clean();
    camera_settings.exposure_drift = 0.0;
  }
  camera_settings.effects.seed = o.seed;
  hal::SimCamera camera(config.camera, scene, camera_settings, camera_pose, o.seed);
  std::string error;
  if (!board.open(error) || !camera.open(error)) {
    std::fprintf(stderr, "aumer sim: %s\n", error.c_str());
    return 2;
  }
  vision::CeilingEstimator estimator(config.estimator_settings());
  const bool thesis_method = config.estimator_method == "thesis";  // estimator.method in the config

  // The thesis' six fusion schemes (Tables 7.1, 7.2).
  const odometry::OdometryGeometry geometry{drive.wheel_radius_m, drive.half_wheelbase_m,
                                            model::derive(drive).counts_per_wheel_rev};
  std::vector<odometry::FusionScheme> schemes = {
      {"enc", true, odometry::VisionUse::kNone, geometry},
      {"enc_heading", true, odometry::VisionUse::kHeading, geometry},
      {"enc_heading_lateral", true, odometry::VisionUse::kHeadingAndLateral, geometry},
      {"vel", false, odometry::VisionUse::kNone, geometry},
      {"vel_heading", false, odometry::VisionUse::kHeading, geometry},
      {"vel_heading_lateral", false, odometry::VisionUse::kHeadingAndLateral, geometry}};
  const odometry::Pose2 start{o.start_lateral_m, 0.0, o.start_heading_deg / kRadToDeg};
  for (auto& s : schemes)
    s.reset(start);
  std::vector<double> J(schemes.size() + 1, 0.0);  // the six schemes, then the EKF
  fusion::PoseFilter filter;
  bool filter_started = false;
  std::optional<std::pair<std::int32_t, std::int32_t>> last_counts;
  control::NavigatorSettings nav_settings;
  nav_settings.cruise_speed_mps = o.speed_mps;
  // A frame is "late" only after the camera's own period and latency have passed.
  nav_settings.features_grace_s = std::max(0.6, 1.0 / o.camera_rate_hz + o.latency_s + 0.3);
  nav_settings.features_stop_s = nav_settings.features_grace_s + 2.0;
  control::Navigator navigator(nav_settings);
  const model::DriveGeometry drive_geometry{drive.wheel_radius_m, drive.half_wheelbase_m, 2.94};
  std::uint64_t last_vision_capture_us = 0;
  double latency_sum = 0, latency_max = 0;
  int latency_count = 0, degenerate_splines = 0;
  double cmd_v = 0, cmd_omega = 0;
  double stopped_since_s = -1;

  trajectory << "t_s,x_true_m,y_true_m,heading_true_deg,cmd_v_mps,cmd_omega_radps,vision_ok,x_vision_m,"
                "heading_vision_deg";
  for (const auto& s : schemes)
    trajectory << ",x_" << s.name() << "_m,heading_" << s.name() << "_deg";
  trajectory << ",x_ekf_m,heading_ekf_deg,sigma_x_ekf_m,sigma_heading_ekf_deg\n";

  std::uint64_t t_us = 1000;
  board.advance_to(t_us);
  board.send_enable(true);
  {
    std::string refused;
    control::NavigatorInputs in;
    navigator.start(in, refused);
  }
  std::optional<vision::PoseEstimate> last_estimate;
  bool failed = false;
  std::string failure;
  // One control decision: navigator speed, tracker curvature, scaling, wheel references (eqs. 6.82, 4.11).
  auto command = [&](std::uint64_t now_us, std::uint64_t caused_by_capture_us) {
    control::NavigatorInputs in;
    in.now_us = now_us;
    in.last_vision_us = last_vision_capture_us;
    control::TrackerPose pose;
    if (o.feedback == "ekf" && filter_started) {
      const auto& m = filter.state().mean;
      pose = {m.x(), m.y(), m.z()};
      in.pose_valid = true;
    } else if (o.feedback == "vision" && last_estimate && last_estimate->ok) {
      pose = {last_estimate->lateral_m, schemes[0].pose().y_m, last_estimate->heading_rad};
      in.pose_valid = true;
    }
    in.heading_rad = pose.heading_rad;
    const auto telemetry = board.latest();
    in.battery_empty = telemetry && telemetry->battery_state == 'E';
    in.link_up = board.link_state(now_us) == hal::LinkState::kUp;
    const control::NavigatorOutput nav = navigator.step(in);
    double v = 0, omega = 0;
    if (nav.drive) {
      const control::SteeringCommand steer =
          control::steer(controller, pose, o.lateral_target_m, o.lookahead_m, o.tension_m);
      degenerate_splines += steer.spline_degenerate;
      v = nav.speed_mps;
      omega = steer.curvature_per_m * nav.speed_mps;  // eq. 6.82: ω = κ(0)·v
    }
    const control::WheelCommand w =
        control::wheel_command(drive_geometry, v, omega, protocol::kMaxSpeedRefMradps);
    cmd_v = w.v_mps;
    cmd_omega = w.omega_radps;
    board.send_speed(w.left_mradps, w.right_mradps);
    if (caused_by_capture_us) {
      // Capture → command on the wire: the frame's latency, then the 10-byte S frame at 9600 8N1.
      const double latency = (now_us - caused_by_capture_us) * 1e-6 + 10 * 10 / 9600.0;
      latency_sum += latency;
      latency_max = std::max(latency_max, latency);
      ++latency_count;
    }
    if (!nav.drive && !nav.reason.empty()) {
      if (stopped_since_s < 0) stopped_since_s = now_us * 1e-6;
      failure = nav.reason;
    } else {
      stopped_since_s = -1;
    }
  };
  double previous_left = 0, previous_right = 0, previous_y = body.y_m();
  std::uint64_t last_command_us = 0, last_row_us = 0, last_telemetry_stamp = 0;
  int frames = 0, frames_ok = 0;
  double max_abs_heading = 0, tracking_J = 0;
  odometry::Pose2 odometry_at_last_frame = start;
  const double limit_s = 3.0 * o.distance_m / o.speed_mps + 10.0;
  const double half_corridor = 1.0;
  while (body.y_m() - start.y_m < o.distance_m) {
    t_us += 1000;
    const double t_s = t_us * 1e-6;
    // Host: a command every telemetry period, and at once after each frame (below).
    if (t_us - last_command_us >= 66000) {
      command(t_us, 0);
      last_command_us = t_us;
    }
    board.advance_to(t_us);
    auto& drive_train = board.port().drive_train();
    body.step(drive_train.left_angle_rad() - previous_left, drive_train.right_angle_rad() - previous_right);
    previous_left = drive_train.left_angle_rad();
    previous_right = drive_train.right_angle_rad();
    // Telemetry → odometry.
    if (const auto telemetry = board.latest(); telemetry && telemetry->stamp_us != last_telemetry_stamp) {
      const double dt = last_telemetry_stamp ? (telemetry->stamp_us - last_telemetry_stamp) * 1e-6 : 0.0;
      last_telemetry_stamp = telemetry->stamp_us;
      for (auto& s : schemes)
        s.on_telemetry(telemetry->left_counts, telemetry->right_counts, telemetry->left_speed_mradps * 1e-3,
                       telemetry->right_speed_mradps * 1e-3, dt);
      if (last_counts && filter_started) {
        const double metres_per_count = 2 * M_PI * geometry.wheel_radius_m / geometry.counts_per_wheel_rev;
        const double dl = (telemetry->left_counts - last_counts->first) * metres_per_count;
        const double dr = (telemetry->right_counts - last_counts->second) * metres_per_count;
        filter.predict(telemetry->stamp_us, 0.5 * (dl + dr), (dr - dl) / (2 * geometry.half_wheelbase_m));
      }
      last_counts = std::make_pair(telemetry->left_counts, telemetry->right_counts);
      if (telemetry->battery_state == 'E') {
        failed = true;
        failure = "battery empty";
      }
    }
    // Camera → estimator (tracking from the last estimate and the odometry since).
    if (auto frame = camera.grab(t_us)) {
      ++frames;
      const odometry::Pose2& odo = schemes[0].pose();
      vision::PoseEstimate estimate;
      if (thesis_method) {
        estimate = vision::estimate_thesis(config.estimator_settings(), frame->gray);  // §6.5.1, no tracking
      } else if (last_estimate && last_estimate->ok) {
        const vision::TrackingPrior prior =
            last_estimate->predict(odo.heading_rad - odometry_at_last_frame.heading_rad,
                                   odo.x_m - odometry_at_last_frame.x_m, config.scene);
        estimate = estimator.estimate(frame->gray, &prior);
      } else {
        estimate = estimator.estimate(frame->gray);
      }
      odometry_at_last_frame = odo;
      last_estimate = estimate;
      if (estimate.ok) {
        ++frames_ok;
        for (auto& s : schemes)
          s.on_vision(estimate.heading_rad, estimate.lateral_m);
        if (!filter_started) {
          // The first frame fixes x and θ; y starts with the odometry's.
          filter.reset(last_telemetry_stamp ? last_telemetry_stamp : t_us,
                       Eigen::Vector3d(estimate.lateral_m, schemes[0].pose().y_m, estimate.heading_rad),
                       Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal().toDenseMatrix());
          filter_started = true;
        } else {
          filter.correct(frame->capture_us, estimate.heading_rad, estimate.lateral_m);
        }
        last_vision_capture_us = frame->capture_us;
        command(t_us, frame->capture_us);
        last_command_us = t_us;
      }
    }
    // Performance indices, eq. 7.1: ∫|x_est − x_true| dy.
    const double dy = std::abs(body.y_m() - previous_y);
    previous_y = body.y_m();
    for (size_t i = 0; i < schemes.size(); ++i)
      J[i] += std::abs(schemes[i].pose().x_m - body.x_m()) * dy;
    if (filter_started) J.back() += std::abs(filter.state().mean.x() - body.x_m()) * dy;
    tracking_J += std::abs(body.x_m() - o.lateral_target_m) * dy;
    max_abs_heading = std::max(max_abs_heading, std::abs(body.heading_rad()));
    if (t_us - last_row_us >= 50000) {
      last_row_us = t_us;
      char row[256];
      const bool vision_ok = last_estimate && last_estimate->ok;
      std::snprintf(row, sizeof row, "%.3f,%.5f,%.5f,%.4f,%.4f,%.5f,%d,%.5f,%.4f", t_s, body.x_m(),
                    body.y_m(), body.heading_rad() * kRadToDeg, cmd_v, cmd_omega, vision_ok ? 1 : 0,
                    vision_ok ? last_estimate->lateral_m : NAN,
                    vision_ok ? last_estimate->heading_rad * kRadToDeg : NAN);
      trajectory << row;
      for (const auto& s : schemes) {
        std::snprintf(row, sizeof row, ",%.5f,%.4f", s.pose().x_m, s.pose().heading_rad * kRadToDeg);
        trajectory << row;
      }
      const auto& f = filter.state();
      std::snprintf(row, sizeof row, ",%.5f,%.4f,%.5f,%.4f\n", filter_started ? f.mean.x() : NAN,
                    filter_started ? f.mean.z() * kRadToDeg : NAN, std::sqrt(f.covariance(0, 0)),
                    std::sqrt(f.covariance(2, 2)) * kRadToDeg);
      trajectory << row;
    }
    if (std::abs(body.x_m()) > half_corridor - drive.half_wheelbase_m) {
      failed = true;
      failure = "left the corridor: the robot reached the wall";
    }
    if (stopped_since_s >= 0 && t_s - stopped_since_s > 5.0) {
      failed = true;  // `failure` holds the navigator's reason
    }
    if (t_s > limit_s) {
      failed = true;
      failure = "stuck: the distance was not covered in time";
    }
    if (failed) break;
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double duration_s = t_us * 1e-6;

  if (!failed) failure.clear();
  nlohmann::ordered_json summary;
  summary["ok"] = !failed;
  summary["distance_m"] = round_to(body.y_m() - start.y_m, 4);
  summary["duration_s"] = round_to(duration_s, 3);
  summary["failed"] = failed;
  summary["failure"] = failure;
  summary["max_abs_heading_deg"] = round_to(max_abs_heading * kRadToDeg, 4);
  summary["final_lateral_m"] = round_to(body.x_m(), 5);
  summary["vision_ok_fraction"] = frames ? round_to(double(frames_ok) / frames, 4) : 0.0;
  nlohmann::ordered_json j_m2;
  for (size_t i = 0; i < schemes.size(); ++i)
    j_m2[schemes[i].name()] = round_to(J[i], 5);
  j_m2["ekf"] = round_to(J.back(), 5);
  summary["J_m2"] = j_m2;
  summary["tracking_J_m2"] = round_to(tracking_J, 5);
  summary["frames"] = frames;
  summary["camera_rate_hz"] = o.camera_rate_hz;
  summary["latency_s"] = o.latency_s;
  summary["seed"] = o.seed;
  summary["controller"] = o.controller;
  summary["feedback"] = o.feedback;
  summary["estimator"] = config.estimator_method;
  summary["camera"] = o.camera;
  summary["tension_m"] = o.tension_m;
  summary["lookahead_m"] = o.lookahead_m;
  summary["degenerate_splines"] = degenerate_splines;
  summary["ekf_gated"] = filter.gated();
  summary["capture_to_command_latency_s"] = {
      {"mean", round_to(latency_count ? latency_sum / latency_count : 0.0, 4)},
      {"max", round_to(latency_max, 4)}};
  summary["wall_s"] = round_to(wall_s, 3);
  summary["real_time_factor"] = round_to(duration_s / std::max(wall_s, 1e-9), 1);
  std::ofstream(std::filesystem::path(o.out_dir) / "summary.json") << summary.dump(2) << "\n";
  std::fprintf(stderr, "aumer sim: %.2f m in %.1f s simulated (%.1f s wall, %.0fx real time)%s%s\n",
               body.y_m() - start.y_m, duration_s, wall_s, duration_s / std::max(wall_s, 1e-9),
               failed ? ": " : "", failure.c_str());
  return failed ? 1 : 0;
}

}  // namespace aumer::app
