// `aumer sim`: the closed loop camera → estimator → EKF → pose tracker → motor board → physics, headless, on
// a simulated clock (deterministic for a seed, faster than real time). It is the console's own loop: the same
// Engine stepped by the same EngineRunner, against the simulated robot in lockstep (LockstepRobot); the
// chapter-7 schemes and J only observe it (FusionRecorder). CONVENTIONS.md fixes the options and the files.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "app/cli/commands.h"
#include "app/cli/input_file.h"
#include "app/config/config.h"
#include "app/engine/clock.h"
#include "app/engine/engine.h"
#include "app/engine/engine_runner.h"
#include "app/log/json_text.h"
#include "app/sim/sim_experiment.h"
#include "app/sim/sim_robot.h"
#include "app/version/version.h"
#include "core/control/drive_command.h"
#include "core/model/drive_train.h"
#include "core/sim/ceiling_renderer.h"

namespace aumer::app {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

double round_to(double value, int decimals) {
  const double scale = std::pow(10.0, decimals);
  return std::round(value * scale) / scale;
}

// `--preset thesis`: the §7.3 experiment with the code that ran (Appendix C), for every option not named on
// the command line. The estimator and the gains have no sim option: the preset sets them over the config.
void apply_thesis_options(SimOptions& o) {
  auto unless_given = [&](const char* name, auto& field, auto value) {
    if (std::find(o.given.begin(), o.given.end(), name) == o.given.end()) field = value;
  };
  unless_given("--distance", o.distance_m, 13.2);  // §7.3: 13.2 m at 0.23 m/s
  unless_given("--speed", o.speed_mps, 0.23);
  unless_given("--camera-rate", o.camera_rate_hz, 2.0);  // §7.2: 2 frames/s, ~0.5 s behind
  unless_given("--latency", o.latency_s, 0.5);
  unless_given("--tension", o.tension_m, 1.524);    // s = 60 in
  unless_given("--lookahead", o.lookahead_m, 1.2);  // 48 in
  unless_given("--controller", o.controller, std::string("thesis-spline"));
  unless_given("--feedback", o.feedback, std::string("vision"));  // Homography.m's pose drove the spline
  unless_given("--camera", o.camera, std::string("lab"));         // the thesis' lab, light walls
}

void apply_thesis_preset(SimOptions& o, AumerConfig& config) {
  apply_thesis_options(o);
  config.estimator_method = vision::EstimatorMethod::kThesis;
  // Every answer of the listing reached the spline (its wrong lines are the noise chapter 7's results carry),
  // so the runner-pair step aumer adds after it is off here.
  config.thesis_runner_pair_check = false;
  config.motor_board.kc = kThesisGains.kc;
  config.motor_board.ki = kThesisGains.ki;
}

}  // namespace

// Without a preset, the config's control values hold unless an option names another (researcher tryout: a
// config's speed, tension, look-ahead, lateral target, controller and feedback were replaced by the options'
// defaults without a word; the built-in config has the same values as those defaults). The camera's rate and
// latency are the experiment's own: --camera-rate and --latency, the thesis' 2 Hz and 0.5 s unless named;
// camera.rate_hz and latency_s are the console's simulated camera and file playback.
void apply_config_options(SimOptions& o, const AumerConfig& config) {
  if (o.preset != "aumer") return;
  auto unless_given = [&](const char* name, auto& field, auto value) {
    if (std::find(o.given.begin(), o.given.end(), name) == o.given.end()) field = value;
  };
  unless_given("--speed", o.speed_mps, config.control.speed_mps);
  unless_given("--tension", o.tension_m, config.control.tension_m);
  unless_given("--lookahead", o.lookahead_m, config.control.lookahead_m);
  unless_given("--lateral-target", o.lateral_target_m, config.control.lateral_target_m);
  unless_given("--controller", o.controller, std::string(control::to_string(config.control.controller)));
  unless_given("--feedback", o.feedback, std::string(to_string(config.control.feedback)));
}

SimOptions sim_options_for_preset(const std::string& preset) {
  SimOptions o;
  o.preset = preset;
  if (preset == "thesis") apply_thesis_options(o);
  return o;
}

std::string resolve_sim_settings(SimOptions& o, AumerConfig& config) {
  if (o.preset == "thesis")
    apply_thesis_preset(o, config);
  else if (o.preset == "aumer")
    apply_config_options(o, config);
  else
    return "--preset must be aumer or thesis";
  if (!control::parse_controller(o.controller, config.control.controller))
    return "--controller must be spline, pure-pursuit or thesis-spline";
  if (!parse_feedback(o.feedback, config.control.feedback)) return "--feedback must be ekf or vision";
  // The camera's look: --camera, else the config's (camera.source: sim, sim:clean or sim:lab).
  const DeviceSource& source = config.camera_source.source;
  if (std::find(o.given.begin(), o.given.end(), "--camera") == o.given.end() && o.preset != "thesis" &&
      source.is_sim() && !source.target.empty())
    o.camera = source.target;
  if (!sim::camera_look(o.camera)) return "--camera must be realistic, clean or lab";
  // Ranges and finiteness of the numeric options are checked where they are parsed (app/cli.cpp), the speed
  // against the built-in drive train's top speed; here against this config's, which the engine caps every
  // wheel command at (researcher tryout: --speed 0.2 on a 0.132 m/s vehicle drove as --speed 0.132 did while
  // summary.json said 0.2). Under --preset thesis an unnamed speed is the preset's 0.23 m/s.
  const bool speed_named = std::find(o.given.begin(), o.given.end(), "--speed") != o.given.end();
  if (std::string too_fast = speed_above_top(
          config, o.config_path, speed_named ? "--speed" : "--preset " + o.preset + "'s speed", o.speed_mps);
      !too_fast.empty())
    return too_fast;
  config.control.speed_mps = o.speed_mps;
  config.control.tension_m = o.tension_m;
  config.control.lookahead_m = o.lookahead_m;
  config.control.lateral_target_m = o.lateral_target_m;
  config.camera_source.rate_hz = o.camera_rate_hz;
  config.camera_source.latency_s = o.latency_s;

  // The simulated corridor is 2 m wide: a start or a target where the wheels touch a wall is no experiment
  // (`--start-lateral 0.8` ended at t = 0, "the robot reached the wall"; CLI review). A config's target was
  // checked as it loaded (config.cpp, the same rule), so a target refused here is the option's.
  for (const auto& [option, value] : {std::pair<std::string, double>{"--start-lateral", o.start_lateral_m},
                                      {"--lateral-target", o.lateral_target_m}})
    if (std::string wall = lateral_at_the_wall(config, option, value); !wall.empty()) return wall;
  return {};
}

nlohmann::ordered_json recorded_settings(const SimOptions& o, const AumerConfig& config) {
  nlohmann::ordered_json settings;
  settings["preset"] = o.preset;
  settings["controller"] = control::to_string(config.control.controller);
  settings["feedback"] = to_string(config.control.feedback);
  settings["estimator"] = vision::to_string(config.estimator_method);
  // Whether the thesis method refuses a pose without a runner pair (off under --preset thesis, as it ran);
  // only for a thesis method, where it means something.
  if (vision::is_thesis(config.estimator_method))
    settings["thesis_runner_pair_check"] = config.thesis_runner_pair_check;
  settings["camera"] = o.camera;
  settings["lateral_target_m"] = o.lateral_target_m;  // tracking_J_m2 is measured from it
  settings["gains"] = {{"kc", config.motor_board.kc}, {"ki", config.motor_board.ki}};
  return settings;
}

int run_sim(const SimOptions& options) {
  const ConfigResult loaded = load_config(options.config_path);
  if (!loaded.config) {
    std::fprintf(stderr, "aumer sim: %s\n", loaded.error.c_str());
    return 2;
  }
  // The experiment's options are engine settings: the config the engine runs with.
  AumerConfig config = *loaded.config;
  SimOptions o = options;
  if (const std::string refused = resolve_sim_settings(o, config); !refused.empty()) {
    std::fprintf(stderr, "aumer sim: %s\n", refused.c_str());
    return 2;
  }
  std::string why = prepare_output_folder(o.out_dir);
  std::ofstream trajectory;
  if (why.empty()) {
    // An earlier run's summary must not sit beside this run's trajectory (researcher tryout: an interrupted
    // run left the old, complete summary.json next to its own cut trajectory.csv).
    std::error_code ec;
    std::filesystem::remove(std::filesystem::path(o.out_dir) / "summary.json", ec);
    if (ec) why = "summary.json of an earlier run cannot be removed (" + ec.message() + ")";
  }
  if (why.empty()) {
    trajectory.open(std::filesystem::path(o.out_dir) / "trajectory.csv");
    if (!trajectory) why = "trajectory.csv cannot be created";
  }
  if (!why.empty()) {
    std::fprintf(stderr, "aumer sim: cannot write to '%s': %s\n", o.out_dir.c_str(), why.c_str());
    return 2;
  }
  const auto wall_start = std::chrono::steady_clock::now();

  // The simulated robot: the world with the run's odometry errors and start pose, the camera and scene.
  SimSetup setup = SimSetup::from(config);
  setup.errors.left_radius_scale = 1.0 - 0.5 * o.radius_error;
  setup.errors.right_radius_scale = 1.0 + 0.5 * o.radius_error;
  setup.errors.wheelbase_scale = 1.0 + o.wheelbase_error;
  setup.errors.slip_fraction_stddev = o.slip;
  setup.errors.encoder_noise_counts = o.encoder_noise_counts;
  setup.mount_roll_error_rad = o.mount_roll_error_deg / kRadToDeg;
  setup.seed = o.seed;
  setup.start = {o.start_lateral_m, 0.0, o.start_heading_deg / kRadToDeg};
  setup.set_look(o.camera, config);
  LockstepRobot robot(config, setup);
  SimulatedClock clock(1000, [&](std::uint64_t t_us) { robot.advance_to(t_us); });
  Engine engine(config, robot.board(), robot.camera());
  std::string error;
  if (!engine.open(clock.now_us(), error)) {
    std::fprintf(stderr, "aumer sim: %s\n", error.c_str());
    return 2;
  }
  EngineRunner runner(engine, clock, config.control.rate_hz);

  const model::DriveTrainParams drive = config.vehicle.drive_train();
  const odometry::OdometryGeometry geometry{drive.wheel_radius_m, drive.half_wheelbase_m,
                                            model::derive(drive).counts_per_wheel_rev};
  FusionRecorder recorder(geometry, setup.start, o.lateral_target_m);
  trajectory << "t_s,x_true_m,y_true_m,heading_true_deg,cmd_v_mps,cmd_omega_radps,vision_ok,x_vision_m,"
                "heading_vision_deg";
  for (const auto& scheme : recorder.schemes())
    trajectory << ",x_" << scheme.name() << "_m,heading_" << scheme.name() << "_deg";
  trajectory << ",x_ekf_m,heading_ekf_deg,sigma_x_ekf_m,sigma_heading_ekf_deg\n";
  // A row every 50 ms of simulated time, and the last step's (the run's final state: researcher tryout).
  struct RowState {
    std::uint64_t now_us = 0;
    vision::VehiclePose truth;
    double cmd_v_mps = 0, cmd_omega_radps = 0;
    bool vision_ok = false, pose_known = false;
    double vision_lateral_m = 0, vision_heading_rad = 0, sigma_x_m = 0, sigma_heading_rad = 0;
    vision::VehiclePose pose;
  } last_state;
  std::uint64_t last_row_us = 0;
  auto write_row = [&](const RowState& r) {
    last_row_us = r.now_us;
    char row[256];
    std::snprintf(row, sizeof row, "%.3f,%.5f,%.5f,%.4f,%.4f,%.5f,%d,%.5f,%.4f", r.now_us * 1e-6, r.truth.x_m,
                  r.truth.y_m, model::reported_heading_deg(r.truth.heading_rad), r.cmd_v_mps,
                  r.cmd_omega_radps, r.vision_ok ? 1 : 0, r.vision_ok ? r.vision_lateral_m : NAN,
                  r.vision_ok ? model::reported_heading_deg(r.vision_heading_rad) : NAN);
    trajectory << row;
    for (const auto& scheme : recorder.schemes()) {  // as of the last observation, which this row is
      std::snprintf(row, sizeof row, ",%.5f,%.4f", scheme.pose().x_m,
                    model::reported_heading_deg(scheme.pose().heading_rad));
      trajectory << row;
    }
    std::snprintf(row, sizeof row, ",%.5f,%.4f,%.5f,%.4f\n", r.pose_known ? r.pose.x_m : NAN,
                  r.pose_known ? model::reported_heading_deg(r.pose.heading_rad) : NAN,
                  r.pose_known ? r.sigma_x_m : NAN, r.pose_known ? r.sigma_heading_rad * kRadToDeg : NAN);
    trajectory << row;
  };
  // The run ends at the shutdown's first snapshot (the stop); the steps that then brake the wheels to rest
  // before the motors go off are not part of the experiment.
  std::optional<EngineSnapshot> end_snapshot;
  vision::VehiclePose end_truth;
  std::uint64_t end_frames_dropped = 0;  // the camera's count then (it went on counting over the shutdown)
  runner.add_observer([&](const EngineSnapshot& s) {
    if (end_snapshot) return;
    const vision::VehiclePose truth = robot.pose();
    if (s.shutting_down) {
      end_snapshot = s;
      end_truth = truth;
      end_frames_dropped = robot.camera().dropped_frames();
    }
    recorder.observe(s, truth);
    RowState& r = last_state;
    r.now_us = s.now_us;
    r.truth = truth;
    r.cmd_v_mps = s.cmd_v_mps;
    r.cmd_omega_radps = s.cmd_omega_radps;
    r.vision_ok = s.estimate && s.estimate->ok;
    if (r.vision_ok) {
      r.vision_lateral_m = s.estimate->lateral_m;
      r.vision_heading_rad = s.estimate->heading_rad;
    }
    r.pose_known = s.pose_known;
    r.pose = s.pose;
    r.sigma_x_m = s.sigma_x_m;
    r.sigma_heading_rad = s.sigma_heading_rad;
    if (last_row_us && s.now_us - last_row_us < 50000) return;
    write_row(r);
  });

  // The operator of the experiment: Start once the pose is known, then watch for the end or a failure.
  const double limit_s = 3.0 * o.distance_m / o.speed_mps + 10.0;
  const double half_corridor_m = kHalfCorridorM;
  const double start_deadline_s = 10.0 + 2.0 / o.camera_rate_hz + o.latency_s;
  bool failed = false, start_posted = false, started = false;
  std::string failure;
  double stopped_since_s = -1;
  std::uint64_t events_seen = 0;
  runner.run_until([&](std::uint64_t now_us) {
    const double t_s = now_us * 1e-6;
    const EngineSnapshot s = runner.snapshot();
    for (const EngineEvent& event : runner.events_since(events_seen)) {
      const std::string refused = "autonomous: Start refused: ";
      if (event.text.rfind(refused, 0) == 0) {
        failed = true;
        failure = "Start refused: " + event.text.substr(refused.size());
      }
    }
    const vision::VehiclePose truth = robot.pose();
    if (!start_posted && s.pose_known && s.link == hal::LinkState::kUp) {
      start_posted = true;
      runner.post([](Engine& e) {
        std::string reason;
        e.start_auto(reason);
      });
    } else if (!start_posted && t_s > std::min(start_deadline_s, limit_s)) {
      failed = true;
      failure = s.frames_ok ? "no link to the motor board" : "no pose: no camera frame gave an estimate";
      if (!s.frames_ok && s.estimate && !s.estimate->error.empty())
        failure += " (the last: " + s.estimate->error + ")";
    }
    if (s.mode == control::Mode::kAuto) started = true;
    if (started && s.mode == control::Mode::kManual) {
      failed = true;  // the navigator gave up (e.g. the battery): its reason says why
      failure = s.reason.empty() ? "autonomous driving ended" : s.reason;
    }
    if (s.mode == control::Mode::kAuto && s.auto_state == control::AutoState::kStopped) {
      if (stopped_since_s < 0) stopped_since_s = t_s;
      if (t_s - stopped_since_s > 5.0) {
        failed = true;
        failure = s.reason;
        if (s.estimate && !s.estimate->ok && !s.estimate->error.empty())
          failure += " (the last: " + s.estimate->error + ")";
      }
    } else {
      stopped_since_s = -1;
    }
    if (std::abs(truth.x_m) > half_corridor_m - drive.half_wheelbase_m) {
      failed = true;
      failure = "left the corridor: the robot reached the wall";
    }
    // The runners look the same from both ends of the corridor, so a robot set down facing back along it
    // (within about 20° of 180°; further round, the runners are out of view and there is no pose) takes its
    // view for forward and tracks the line the other way (it drove 41.6 m along
    // −Y at --start-heading 180 before the time limit called it "stuck"). The engine cannot tell; the
    // experiment can.
    if (!failed && truth.y_m - setup.start.y_m <= -o.distance_m) {
      failed = true;
      char text[240];
      std::snprintf(text, sizeof text,
                    "drove the wrong way: %g m along -Y; set down facing back along the corridor "
                    "(start heading %.1f deg), the ceiling's runners look the same both ways and the robot "
                    "took its view for forward",
                    o.distance_m, model::reported_heading_deg_as_given(o.start_heading_deg));
      failure = text;
    }
    if (t_s > limit_s && !failed) {
      failed = true;
      failure = "stuck: the distance was not covered in time";
    }
    return !failed && truth.y_m - setup.start.y_m < o.distance_m;
  });
  if (last_state.now_us && last_state.now_us != last_row_us) write_row(last_state);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const EngineSnapshot s = end_snapshot ? *end_snapshot : engine.snapshot();
  const vision::VehiclePose truth = end_snapshot ? end_truth : robot.pose();
  const double duration_s = s.now_us * 1e-6;

  nlohmann::ordered_json summary;
  summary["ok"] = !failed;
  summary["aumer"] = version();  // which build produced the run
  summary["preset"] = o.preset;
  summary["distance_m"] = round_to(truth.y_m - setup.start.y_m, 4);
  summary["duration_s"] = round_to(duration_s, 3);
  summary["failed"] = failed;
  summary["failure"] = failed ? failure : "";
  summary["max_abs_heading_deg"] = round_to(recorder.max_abs_heading_rad() * kRadToDeg, 4);
  summary["final_lateral_m"] = round_to(truth.x_m, 5);
  summary["vision_ok_fraction"] = s.frames ? round_to(double(s.frames_ok) / s.frames, 4) : 0.0;
  const auto optional_number = [](std::optional<double> value, double scale, int decimals) {
    return value ? nlohmann::ordered_json(round_to(*value * scale, decimals))
                 : nlohmann::ordered_json(nullptr);
  };
  // Every J only over data it had (FusionRecorder): null over no distance, and for a scheme using vision
  // (or the filter) when no frame gave a pose.
  nlohmann::ordered_json j_m2;
  for (std::size_t i = 0; i < recorder.schemes().size(); ++i)
    j_m2[recorder.schemes()[i].name()] = optional_number(recorder.scheme_J_m2(i), 1.0, 5);
  j_m2["ekf"] = optional_number(recorder.filter_J_m2(), 1.0, 5);
  summary["J_m2"] = j_m2;
  summary["tracking_J_m2"] = optional_number(recorder.tracking_J_m2(), 1.0, 5);
  summary["heading_rms_after_3m_deg"] = optional_number(recorder.heading_rms_after_3m_rad(), kRadToDeg, 4);
  summary["lateral_rms_after_3m_m"] = optional_number(recorder.lateral_rms_after_3m_m(), 1.0, 5);
  // J as the thesis computed it (§7.3): on the estimated Δy, from data low-pass filtered; beside the J above,
  // which integrates over the true Δy.
  nlohmann::ordered_json thesis_j;
  for (std::size_t i = 0; i < recorder.schemes().size(); ++i)
    thesis_j[recorder.schemes()[i].name()] = optional_number(recorder.thesis_scheme_J_m2(i), 1.0, 5);
  summary["thesis_J_m2"] = thesis_j;
  summary["thesis_J_filter_alpha"] = FusionRecorder::kThesisFilterAlpha;
  // The six schemes with each vision pose at its capture time (J_m2's take effect when they arrive, as the
  // thesis' log stamped them): the latency's part of J_m2, and a like-for-like comparison with the EKF.
  nlohmann::ordered_json at_capture_j;
  for (std::size_t i = 0; i < recorder.schemes().size(); ++i)
    at_capture_j[recorder.schemes()[i].name()] = optional_number(recorder.at_capture_J_m2(i), 1.0, 5);
  summary["J_at_capture_m2"] = at_capture_j;
  summary["gains"] = {{"kc", s.kc}, {"ki", s.ki}};
  summary["frames"] = s.frames;
  // Frames the camera captured while the engine was still to take the one before (a camera faster than the
  // control loop): dropped, the engine given the newest.
  summary["frames_dropped"] = end_snapshot ? end_frames_dropped : robot.camera().dropped_frames();
  summary["camera_rate_hz"] = o.camera_rate_hz;
  summary["latency_s"] = o.latency_s;
  summary["seed"] = o.seed;
  // The settings the run took from its preset, its config and its options, under the keys `aumer sweep
  // --collect` tells a job's run from another's by (recorded_settings; the preset and the gains are above,
  // the gains as the engine ran them).
  const nlohmann::ordered_json settings = recorded_settings(o, config);
  for (const auto& [key, value] : settings.items())
    if (!summary.contains(key)) summary[key] = value;
  summary["tension_m"] = o.tension_m;
  summary["lookahead_m"] = o.lookahead_m;
  // The look-ahead that steered: the spline raises the one asked to keep its damping (control::
  // damped_lookahead_m), so at tension 1.524 m every look-ahead up to 1.44 m steers as 1.44 m (researcher
  // tryout: --lookahead 0.1 to 1.2 gave byte-identical trajectories, their summaries 0.1 to 1.2).
  summary["steering_lookahead_m"] =
      round_to(control::steering_lookahead_m(config.control.controller, o.lookahead_m, o.tension_m), 5);
  // What was asked for, beside what was measured (distance_m): `aumer sweep --collect` tells a job's run from
  // another's by them.
  summary["requested_distance_m"] = o.distance_m;
  summary["speed_mps"] = o.speed_mps;
  summary["start_lateral_m"] = o.start_lateral_m;
  summary["start_heading_deg"] = model::reported_heading_deg_as_given(o.start_heading_deg);
  summary["degenerate_splines"] = s.degenerate_splines;
  summary["ekf_gated"] = s.filter_gated;
  summary["ekf_relocalised"] = s.relocalisations;  // restarts from frames that agreed and not with it
  // Null without a frame that led to a command (a run without poses has no latency, not one of 0 s).
  summary["capture_to_command_latency_s"] =
      s.capture_to_command_count
          ? nlohmann::ordered_json{{"mean",
                                    round_to(s.capture_to_command_sum_s / s.capture_to_command_count, 4)},
                                   {"max", round_to(s.capture_to_command_max_s, 4)}}
          : nlohmann::ordered_json{{"mean", nullptr}, {"max", nullptr}};
  summary["engine_steps"] = s.steps;
  summary["wall_s"] = round_to(wall_s, 3);
  summary["real_time_factor"] = round_to(duration_s / std::max(wall_s, 1e-9), 1);
  // What could not be written is a failure, not a result: a sweep or a script must not read a truncated
  // trajectory or an empty summary as a run.
  trajectory.close();
  std::string write_error;
  const std::filesystem::path out(o.out_dir);
  if (trajectory.fail())
    write_error = (out / "trajectory.csv").string() + ": not all of it could be written";
  else
    write_text_file((out / "summary.json").string(),
                    summary.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n",
                    write_error);
  if (!write_error.empty()) {
    std::fprintf(stderr, "aumer sim: cannot write %s\n", write_error.c_str());
    nlohmann::ordered_json not_written;  // stdout says so too, as every command's does
    not_written["ok"] = false;
    not_written["error"] = "cannot write " + write_error;
    std::printf("%s\n", json_text(not_written).c_str());
    return 1;
  }
  std::printf("%s\n", json_text(summary).c_str());  // the same summary as one JSON line (CONVENTIONS.md)
  std::fprintf(stderr, "aumer sim: %.2f m in %.1f s simulated (%.1f s wall, %.0fx real time)%s%s\n",
               truth.y_m - setup.start.y_m, duration_s, wall_s, duration_s / std::max(wall_s, 1e-9),
               failed ? ": " : "", failed ? failure.c_str() : "");
  return failed ? 1 : 0;
}

}  // namespace aumer::app
