// `aumer sweep`: a grid of `aumer sim` parameters × seeds. Each job is the real `aumer sim` (this executable,
// a process per job: the product's loop, isolated, with its own stdout), up to --jobs at once (default: every
// core). The table of their summaries is written as CSV and JSON Lines, with a heatmap per metric over the
// first two swept parameters. --print-jobs writes the same jobs as plain command lines instead, for GNU
// parallel or a Slurm array; running `aumer sweep` again with --collect then builds the table from their
// output directories.
#include <fcntl.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "app/cli/cli.h"
#include "app/cli/commands.h"
#include "app/cli/input_file.h"
#include "app/config/config.h"
#include "app/log/json_text.h"

extern char** environ;

namespace aumer::app {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_sweep_stop_requested = 0;

// Shortest text that reads back as the same double (the job's command line holds exactly the grid's value).
std::string number_text(double value) {
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

struct Axis {
  std::string option;  // the `aumer sim` option, e.g. "--tension"
  std::string column;  // its column in the table
  std::vector<double> values;
};

struct Job {
  std::size_t index;
  std::vector<double> values;  // one per axis
  double distance_m;           // --distance, the same for every job
  unsigned seed;
  std::string out_dir;
  std::vector<std::string> argv;  // without the executable
};

std::string shell_quoted(const std::string& word) {
  if (!word.empty() && word.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                              "-_./=:,+%@") == std::string::npos)
    return word;
  std::string quoted = "'";
  for (char c : word)
    quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

std::string executable_path() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("aumer") : self.string();
}

// The metrics of the table that get a heatmap: what the chapter-7 experiment is judged by.
struct Metric {
  const char* column;
  const char* title;
};
constexpr Metric kHeatmapMetrics[] = {{"tracking_J_m2", "tracking J (m^2), integral of |x_true - target| dy"},
                                      {"J_ekf_m2", "EKF J (m^2, eq. 7.1)"},
                                      {"max_abs_heading_deg", "max |heading| (deg)"},
                                      {"heading_rms_after_3m_deg", "heading RMS after 3 m (deg)"}};

// What became of a job in this sweep: run here with an exit code, stopped or never started by an interrupt,
// or run elsewhere (--collect), whose exit code this sweep does not know.
struct JobOutcome {
  std::optional<int> exit_code;
  bool interrupted = false;  // killed by the interrupt, or never started because of it
  bool started = false;
  std::string not_run;  // why a job that never started did not
};

// The last line a job wrote on stderr: why a run that left no summary ended (its one-line error).
std::string last_stderr_line(const Job& job) {
  std::string bytes, error;
  if (!read_input_file((fs::path(job.out_dir) / "stderr.txt").string(), kMaxTextFileBytes, bytes, error))
    return {};
  while (!bytes.empty() && (bytes.back() == '\n' || bytes.back() == '\r'))
    bytes.pop_back();
  return bytes.substr(bytes.find_last_of('\n') == std::string::npos ? 0 : bytes.find_last_of('\n') + 1);
}

// One row of the table from a job's summary.json (null metrics when the run left none).
// `settings`: what every job's run records of its preset, config and options (recorded_settings).
nlohmann::ordered_json row_of(const Job& job, const std::vector<Axis>& axes,
                              const nlohmann::ordered_json& settings, const JobOutcome& outcome) {
  nlohmann::ordered_json row;
  row["job"] = job.index;
  for (std::size_t a = 0; a < axes.size(); ++a)
    row[axes[a].column] = job.values[a];
  row["seed"] = job.seed;
  // Null when unknown (run elsewhere, or never started): not 0, which would say it succeeded.
  row["exit_code"] =
      outcome.exit_code ? nlohmann::ordered_json(*outcome.exit_code) : nlohmann::ordered_json(nullptr);
  const int exit_code = outcome.exit_code.value_or(0);
  std::string bytes, error;
  nlohmann::json summary;
  // A job the interrupt stopped or never started has no result, whatever its folder holds.
  if (!outcome.interrupted &&
      read_input_file((fs::path(job.out_dir) / "summary.json").string(), kMaxTextFileBytes, bytes, error)) {
    summary = nlohmann::json::parse(bytes, nullptr, false);
    if (summary.is_discarded() || !summary.is_object()) {
      summary = nlohmann::json();
      error = job.out_dir + "/summary.json: not a JSON object";
    }
  }
  // A summary left by another run (a different grid in the same --out, or a stale directory under --collect)
  // is not this job's result: the parameters it reports must be the job's.
  if (summary.is_object()) {
    // Every axis (tension, look-ahead, camera rate, latency, speed, start lateral and heading), the seed and
    // the distance asked for (a --distance 1 run was collected as a 13.2 m grid's).
    std::vector<std::pair<std::string, double>> reported = {{"seed", double(job.seed)},
                                                            {"requested_distance_m", job.distance_m}};
    for (std::size_t a = 0; a < axes.size(); ++a)
      reported.emplace_back(axes[a].column, job.values[a]);
    for (const auto& [key, expected] : reported)
      if (!summary.contains(key) || !summary[key].is_number() || summary[key].get<double>() != expected) {
        // (an older aumer's summary has no requested_distance_m: not this build's run either)
        error = job.out_dir + "/summary.json: another run's (" + key +
                (summary.contains(key) ? " differs from the job's)" : " is missing)");
        summary = nlohmann::json();
        break;
      }
    // And what the grid fixes without an axis: the preset, and what the job names by word (CLI review: 1 m
    // aumer runs were collected as a thesis-preset lab grid), and what it takes from the config (researcher
    // tryout: runs made with lateral_target_m 0 were collected as a 0.2 m config's, tracking J 0.008 for
    // 0.19).
    for (const auto& [key, expected] : settings.items()) {
      if (!summary.is_object()) break;
      if (!summary.contains(key) || summary[key] != nlohmann::json::parse(expected.dump())) {
        error = job.out_dir + "/summary.json: another run's (" + key +
                (summary.contains(key) ? " differs from the job's)" : " is missing)");
        summary = nlohmann::json();
      }
    }
  }
  const bool have = summary.is_object();
  auto number_or_null = [&](const nlohmann::json& v) {
    return v.is_number() ? nlohmann::ordered_json(v.get<double>()) : nlohmann::ordered_json(nullptr);
  };
  auto field = [&](const char* key) {
    return have && summary.contains(key) ? summary[key] : nlohmann::json();
  };
  // A run counts as ok only when its own summary says so: no summary, no result. Without one, the reason is
  // the interrupt, or the run's own error line (researcher tryout: a job refused for its start lateral read
  // "summary.json: no such file"), or what is wrong with the summary.
  row["ok"] =
      have && field("ok").is_boolean() && field("ok").get<bool>() && exit_code == 0 && !outcome.interrupted;
  std::string failure;
  if (have) failure = field("failure").is_string() ? field("failure").get<std::string>() : "";
  if (outcome.interrupted)
    failure = outcome.started ? "interrupted: the sweep was stopped during the run" : outcome.not_run;
  else if (!have)
    failure = !last_stderr_line(job).empty() && exit_code != 0 ? last_stderr_line(job)
              : error.empty()                                  ? "no summary.json"
                                                               : error;
  row["failure"] = failure;
  // What the run was: a thesis-preset table must not read as an aumer one, nor one build's run (collected
  // from many machines) as another's.
  for (const char* key : {"preset", "camera", "estimator", "controller", "feedback", "aumer"})
    row[key] = field(key).is_string() ? nlohmann::ordered_json(field(key).get<std::string>())
                                      : nlohmann::ordered_json(nullptr);
  // The target tracking J is measured from (the config's), and the look-ahead that steered: the spline raises
  // the one asked (control::damped_lookahead_m), so look-ahead columns that read the same ran the same.
  for (const char* key : {"lateral_target_m", "steering_lookahead_m"})
    row[key] = number_or_null(field(key));
  for (const char* key :
       {"distance_m", "duration_s", "tracking_J_m2", "max_abs_heading_deg", "heading_rms_after_3m_deg",
        "lateral_rms_after_3m_m", "final_lateral_m", "vision_ok_fraction", "real_time_factor"})
    row[key] = number_or_null(field(key));
  const nlohmann::json j = field("J_m2");
  for (const char* scheme :
       {"enc", "enc_heading", "enc_heading_lateral", "vel", "vel_heading", "vel_heading_lateral", "ekf"})
    row[std::string("J_") + scheme + "_m2"] =
        j.is_object() && j.contains(scheme) ? number_or_null(j[scheme]) : nlohmann::ordered_json(nullptr);
  row["out"] = job.out_dir;
  return row;
}

std::string csv_cell(const nlohmann::ordered_json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
  if (v.is_number_float()) return number_text(v.get<double>());
  if (v.is_number()) return v.dump();
  std::string text = v.get<std::string>(), quoted = "\"";
  for (char c : text)
    quoted += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return quoted + "\"";
}

std::string number_text_4g(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", value);
  return text;
}

// Mean of a metric over the ok runs of each (x, y) cell of the first two swept axes; the other axes and the
// seeds are averaged. Grey where no ok run of the cell has the metric, each cell saying how many of its runs
// were ok and, when some ok ones have no value, how many the mean is over (heatmap_cell_counts).
bool write_heatmap(const std::vector<nlohmann::ordered_json>& rows, const Axis& x_axis, const Axis* y_axis,
                   const Metric& metric, const std::string& path, std::string& error) {
  const int nx = int(x_axis.values.size()), ny = y_axis ? int(y_axis->values.size()) : 1;
  std::vector<double> sum(size_t(nx * ny), 0.0);
  // count: the ok runs with the metric (the mean's); ok: the ok runs, whether the metric has data or not.
  std::vector<int> count(size_t(nx * ny), 0), runs(size_t(nx * ny), 0), ok(size_t(nx * ny), 0);
  for (const auto& row : rows) {
    const auto ix = std::find(x_axis.values.begin(), x_axis.values.end(), row[x_axis.column].get<double>()) -
                    x_axis.values.begin();
    const auto iy =
        y_axis ? std::find(y_axis->values.begin(), y_axis->values.end(), row[y_axis->column].get<double>()) -
                     y_axis->values.begin()
               : 0;
    const size_t cell = size_t(iy * nx + ix);
    ++runs[cell];
    ok[cell] += row["ok"].get<bool>();
    if (row["ok"].get<bool>() && row[metric.column].is_number()) {
      sum[cell] += row[metric.column].get<double>();
      ++count[cell];
    }
  }
  double lo = INFINITY, hi = -INFINITY;
  for (size_t c = 0; c < sum.size(); ++c)
    if (count[c]) lo = std::min(lo, sum[c] / count[c]), hi = std::max(hi, sum[c] / count[c]);
  const int cw = 110, ch = 60, left = 90, top = 50, bottom = 50;
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  int baseline = 0;
  const int title_width = cv::getTextSize(metric.title, font, 0.5, 1, &baseline).width;
  cv::Mat image(top + ny * ch + bottom, std::max(left + nx * cw + 20, title_width + 20), CV_8UC3,
                cv::Scalar(255, 255, 255));
  cv::Mat level(1, 1, CV_8U), colour;
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix) {
      const size_t c = size_t(iy * nx + ix);
      // Rows from the top down in increasing y, as a table reads.
      const cv::Rect box(left + ix * cw, top + iy * ch, cw - 2, ch - 2);
      const std::vector<std::string> counts = heatmap_cell_counts(runs[c], ok[c], count[c]);
      if (count[c]) {
        const double mean = sum[c] / count[c];
        level.at<uchar>(0) = uchar(hi > lo ? std::lround(255.0 * (mean - lo) / (hi - lo)) : 128);
        cv::applyColorMap(level, colour, cv::COLORMAP_VIRIDIS);
        cv::rectangle(image, box, cv::Scalar(colour.at<cv::Vec3b>(0)), cv::FILLED);
        const bool dark = level.at<uchar>(0) < 140;
        const cv::Scalar ink = dark ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0);
        cv::putText(image, number_text_4g(mean), {box.x + 8, box.y + 22}, font, 0.5, ink, 1, cv::LINE_AA);
        for (std::size_t k = 0; k < counts.size(); ++k)
          cv::putText(image, counts[k], {box.x + 8, box.y + 38 + 15 * int(k)}, font, 0.4, ink, 1,
                      cv::LINE_AA);
      } else {  // no ok run with the metric: no value, not a made-up one
        cv::rectangle(image, box, cv::Scalar(190, 190, 190), cv::FILLED);
        for (std::size_t k = 0; k < counts.size(); ++k)
          cv::putText(image, counts[k], {box.x + 8, box.y + 28 + 17 * int(k)}, font, 0.45,
                      cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
    }
  for (int ix = 0; ix < nx; ++ix)
    cv::putText(image, number_text(x_axis.values[size_t(ix)]), {left + ix * cw + 8, top + ny * ch + 18}, font,
                0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(image, x_axis.column, {left, top + ny * ch + 40}, font, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  if (y_axis) {
    for (int iy = 0; iy < ny; ++iy)
      cv::putText(image, number_text(y_axis->values[size_t(iy)]), {8, top + iy * ch + 35}, font, 0.45,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(image, y_axis->column, {8, top - 8}, font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(image, metric.title, {10, 22}, font, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return write_image_file(path, image, error);
}

void draw_progress(std::size_t done, std::size_t total, std::size_t failed, std::size_t running,
                   double elapsed_s) {
  constexpr int kWidth = 30;
  const int filled = total ? int(kWidth * done / total) : kWidth;
  std::string bar(size_t(filled), '#');
  bar.resize(kWidth, '.');
  std::fprintf(stderr, "\raumer sweep: [%s] %zu/%zu jobs, %zu running, %zu failed, %.0f s", bar.c_str(), done,
               total, running, failed, elapsed_s);
  std::fflush(stderr);
}

}  // namespace

std::vector<std::string> heatmap_cell_counts(int runs, int ok, int with_data) {
  std::vector<std::string> lines{std::to_string(ok) + "/" + std::to_string(runs) + " ok"};
  if (with_data < ok) lines.push_back(with_data ? std::to_string(with_data) + " with data" : "no data");
  return lines;
}

int run_sweep(const SweepOptions& o) {
  std::vector<Axis> axes;
  auto add_axis = [&](const char* option, const char* column, const std::vector<double>& values,
                      double default_value) {
    axes.push_back({option, column, values.empty() ? std::vector<double>{default_value} : values});
  };
  // The config is every job's: read here once, so a bad one is one error rather than a failed job each.
  std::string config_bytes, error;
  if (!read_input_file(o.config_path, kMaxTextFileBytes, config_bytes, error)) {
    std::fprintf(stderr, "aumer sweep: %s\n", error.c_str());
    return 2;
  }
  // And checked as every job will check it: an invalid one is exit 2 naming the key, not a grid of failed
  // rows whose reason is only in runs/*/stderr.txt.
  const ConfigResult parsed = parse_config(config_bytes, o.config_path);
  if (!parsed.config) {
    std::fprintf(stderr, "aumer sweep: %s\n", parsed.error.c_str());
    return 2;
  }
  // Unswept parameters take the preset's values (under aumer, the config's control values, as aumer sim
  // takes them), so that every job states what it runs.
  SimOptions defaults = sim_options_for_preset(o.preset);
  apply_config_options(defaults, *parsed.config);
  auto named = [&](const char* name) {
    return std::find(o.given.begin(), o.given.end(), name) != o.given.end();
  };
  const double distance_m = named("--distance") ? o.distance_m : defaults.distance_m;
  add_axis("--tension", "tension_m", o.tension_m, defaults.tension_m);
  add_axis("--lookahead", "lookahead_m", o.lookahead_m, defaults.lookahead_m);
  add_axis("--camera-rate", "camera_rate_hz", o.camera_rate_hz, defaults.camera_rate_hz);
  add_axis("--latency", "latency_s", o.latency_s, defaults.latency_s);
  add_axis("--speed", "speed_mps", o.speed_mps, defaults.speed_mps);
  add_axis("--start-lateral", "start_lateral_m", o.start_lateral_m, defaults.start_lateral_m);
  // Headings as sim reports them (−180 is 180): the table, the jobs and their check then share one value.
  std::vector<double> start_headings_deg = o.start_heading_deg;
  for (double& heading_deg : start_headings_deg)
    heading_deg = model::reported_heading_deg_as_given(heading_deg);
  add_axis("--start-heading", "start_heading_deg", start_headings_deg, defaults.start_heading_deg);
  const std::vector<unsigned> seeds = o.seeds.empty() ? std::vector<unsigned>{defaults.seed} : o.seeds;
  // A start or a target at the wall is refused here, once, as aumer sim would refuse every job (review).
  for (double start_m : o.start_lateral_m)
    if (const std::string wall = lateral_at_the_wall(*parsed.config, "--start-lateral", start_m);
        !wall.empty()) {
      std::fprintf(stderr, "aumer sweep: %s\n", wall.c_str());
      return 2;
    }
  // A speed above this config's top speed is refused here, once, as aumer sim would refuse its jobs.
  for (double speed_mps : o.speed_mps.empty() ? std::vector<double>{defaults.speed_mps} : o.speed_mps)
    if (const std::string too_fast =
            speed_above_top(*parsed.config, o.config_path,
                            o.speed_mps.empty() ? "--preset " + o.preset + "'s speed" : "--speed", speed_mps);
        !too_fast.empty()) {
      std::fprintf(stderr, "aumer sweep: %s\n", too_fast.c_str());
      return 2;
    }
  if (o.preset == "aumer")
    if (const std::string wall = lateral_at_the_wall(
            *parsed.config, "control.lateral_target_m in " + o.config_path + ":", defaults.lateral_target_m);
        !wall.empty()) {
      std::fprintf(stderr, "aumer sweep: %s\n", wall.c_str());
      return 2;
    }
  for (const Axis& axis : axes)
    for (std::size_t i = 0; i < axis.values.size(); ++i)
      for (std::size_t k = 0; k < i; ++k)
        if (axis.values[i] == axis.values[k]) {
          std::fprintf(stderr, "aumer sweep: %s lists %s twice\n", axis.option.c_str(),
                       number_text(axis.values[i]).c_str());
          return 2;
        }
  // A seed listed twice is the same run twice, which the table's means would count as two samples (researcher
  // tryout: --seeds 1,1 ran two identical jobs, while --tension 1,1.0 was refused).
  for (std::size_t i = 0; i < seeds.size(); ++i)
    if (std::find(seeds.begin(), seeds.begin() + i, seeds[i]) != seeds.begin() + i) {
      std::fprintf(stderr, "aumer sweep: --seeds lists %u twice\n", seeds[i]);
      return 2;
    }
  std::size_t total = seeds.size();
  for (const Axis& axis : axes)
    total *= axis.values.size();
  if (total > 100000) {
    std::fprintf(stderr, "aumer sweep: the grid holds %zu jobs, more than 100000\n", total);
    return 2;
  }
  const std::string config = fs::absolute(o.config_path).lexically_normal().string();
  const std::string out_root = fs::absolute(o.out_dir).lexically_normal().string();

  // The grid, the first axis slowest, the seeds fastest.
  std::vector<Job> jobs;
  for (std::size_t n = 0; n < total; ++n) {
    Job job;
    job.index = n;
    job.distance_m = distance_m;
    std::size_t rest = n;
    job.seed = seeds[rest % seeds.size()];
    rest /= seeds.size();
    job.values.resize(axes.size());
    for (std::size_t a = axes.size(); a-- > 0;) {
      job.values[a] = axes[a].values[rest % axes[a].values.size()];
      rest /= axes[a].values.size();
    }
    char name[32];
    std::snprintf(name, sizeof name, "%05zu", n);
    job.out_dir = (fs::path(out_root) / "runs" / name).string();
    job.argv = {"sim", "--config", config, "--out", job.out_dir, "--distance", number_text(distance_m)};
    for (std::size_t a = 0; a < axes.size(); ++a) {
      job.argv.push_back(axes[a].option);
      job.argv.push_back(number_text(job.values[a]));
    }
    job.argv.insert(job.argv.end(), {"--seed", std::to_string(job.seed), "--preset", o.preset});
    // Under a preset, what it sets is passed only when named (as aumer sim's own options are); the camera's
    // look likewise, so that the config's (camera.source: sim:clean, sim:lab) holds unless --camera is named.
    if (named("--camera")) job.argv.insert(job.argv.end(), {"--camera", o.camera});
    for (const auto& [option, value, unnamed] :
         {std::tuple{"--feedback", &o.feedback, &defaults.feedback},
          std::tuple{"--controller", &o.controller, &defaults.controller}})
      if (named(option))
        job.argv.insert(job.argv.end(), {option, *value});
      else if (o.preset == "aumer")
        job.argv.insert(job.argv.end(), {option, *unnamed});
    jobs.push_back(std::move(job));
  }
  // What every job's run records of its preset, config and options (the same for every job: what differs
  // between jobs is on the axes), resolved from a job's own command line as its aumer sim will resolve it.
  nlohmann::ordered_json settings;
  {
    std::vector<const char*> argv{"aumer"};
    for (const std::string& arg : jobs.front().argv)
      argv.push_back(arg.c_str());
    CommandLine line = parse_command_line(int(argv.size()), argv.data());
    AumerConfig job_config = *parsed.config;
    const std::string refused = line.exit_code ? line.error : resolve_sim_settings(line.sim, job_config);
    if (!refused.empty()) {
      std::fprintf(stderr, "aumer sweep: %s\n", refused.c_str());
      return 2;
    }
    settings = recorded_settings(line.sim, job_config);
  }
  const std::string self = executable_path();

  if (o.print_jobs) {  // one plain command line per job: stdout for a scheduler, nothing run here
    for (const Job& job : jobs) {
      std::string line = shell_quoted(self);
      for (const std::string& arg : job.argv)
        line.append(" ").append(shell_quoted(arg));
      std::printf("%s\n", line.c_str());
    }
    return 0;
  }

  std::error_code ec;
  if (o.collect) {
    // Nothing to collect is an error, not a table of failed rows (researcher tryout: --collect on an empty
    // folder created it and wrote a row per job).
    std::size_t found = 0;
    for (const Job& job : jobs)
      found += fs::is_directory(job.out_dir, ec);
    if (!found) {
      std::fprintf(
          stderr,
          "aumer sweep: --collect: none of the %zu jobs' folders is in %s/runs (run the --print-jobs "
          "lines first, with the same grid)\n",
          jobs.size(), out_root.c_str());
      return 2;
    }
    // Nor is a grid none of whose folders holds its own run (a CLI audit: --collect without the grid's
    // options replaced a finished sweep's table by one "another run's" row and removed its heatmaps): a row
    // of a summary that is the job's names its preset.
    std::size_t own = 0, summaries = 0;
    std::string first_failure;
    for (const Job& job : jobs) {
      const nlohmann::ordered_json row = row_of(job, axes, settings, JobOutcome{});
      own += !row["preset"].is_null();
      summaries += fs::exists(fs::path(job.out_dir) / "summary.json", ec);
      if (first_failure.empty() && row["failure"].is_string()) first_failure = row["failure"];
    }
    if (!own) {
      // Other runs' summaries: the options differ from the jobs'; none at all: the jobs have not run (review:
      // both read "collect with the options the jobs ran with").
      std::fprintf(stderr,
                   "aumer sweep: --collect: none of the %zu jobs' folders in %s/runs holds this grid's run "
                   "(%s): %s; nothing was written\n",
                   jobs.size(), out_root.c_str(), first_failure.c_str(),
                   summaries ? "collect with the config and the options the jobs ran with"
                             : "no job has written its summary.json (run the --print-jobs lines first)");
      return 2;
    }
  } else {
    fs::create_directories(fs::path(out_root) / "runs", ec);
    if (ec) {
      std::fprintf(stderr, "aumer sweep: cannot write to '%s': %s\n", o.out_dir.c_str(),
                   ec.message().c_str());
      return 2;
    }
  }
  // Ctrl-C or SIGTERM: no new job starts, the running ones are stopped, and the table holds what finished,
  // marked partial (researcher tryout: an interrupt lost the whole table and left the children running).
  // From here on, the clearing of an earlier sweep's files included (review: an interrupt during it killed
  // the sweep with half of them gone and no table).
  if (!o.collect) {
    struct sigaction on_stop {};
    on_stop.sa_handler = [](int) { g_sweep_stop_requested = 1; };
    sigemptyset(&on_stop.sa_mask);
    on_stop.sa_flags = 0;  // no SA_RESTART: a wait returns EINTR, and the loop sees the request
    sigaction(SIGINT, &on_stop, nullptr);
    sigaction(SIGTERM, &on_stop, nullptr);
  }
  // One sweep writes to a folder at a time (researcher tryout: two sweeps into one --out overwrote each
  // other's runs and tables). The lock is the kernel's, so a killed sweep leaves none behind.
  const std::string lock_path = (fs::path(out_root) / ".sweep.lock").string();
  const bool earlier_sweep = fs::exists(lock_path, ec) || fs::exists(fs::path(out_root) / "sweep.jsonl", ec);
  const int lock = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock < 0) {
    std::fprintf(stderr, "aumer sweep: cannot write to '%s': %s\n", o.out_dir.c_str(), std::strerror(errno));
    return 2;
  }
  if (::flock(lock, LOCK_EX | LOCK_NB) != 0) {
    std::fprintf(stderr,
                 "aumer sweep: another sweep is writing to '%s' (it holds %s); wait for it, or use "
                 "another --out\n",
                 o.out_dir.c_str(), lock_path.c_str());
    ::close(lock);
    return 2;
  }
  // What an earlier sweep left in the folder is not this one's (researcher tryout: a smaller second sweep's
  // table sat beside the first's heatmaps and runs): its heatmaps go, and before a run its tables and its
  // jobs' files, in this grid (a job that does not run must not show the earlier one's result) and beyond
  // it. Only the files a sweep writes, by name, and only in a folder a sweep wrote (review: a user's own
  // files beside them are theirs); a run folder is removed when nothing else is left in it.
  for (const Metric& metric : kHeatmapMetrics)
    fs::remove(fs::path(out_root) / (std::string("heatmap_") + metric.column + ".png"), ec);
  // A run folder is a real folder (not a symlink, whose target is not the sweep's to clear or write into).
  auto real_folder = [&](const fs::path& dir) {
    return fs::symlink_status(dir, ec).type() == fs::file_type::directory;
  };
  if (!o.collect) {
    for (const Job& job : jobs)
      if (fs::symlink_status(job.out_dir, ec).type() != fs::file_type::not_found &&
          !real_folder(job.out_dir)) {
        std::fprintf(stderr, "aumer sweep: %s is not a folder (a symlink or a file): move it away\n",
                     job.out_dir.c_str());
        return 2;
      }
    static const char* const kJobFiles[] = {"summary.json", "summary.json.tmp", "trajectory.csv",
                                            "stdout.jsonl", "stderr.txt"};
    auto clear_job = [&](const fs::path& dir) {
      for (const char* file : kJobFiles)
        fs::remove(dir / file, ec);
      fs::remove(dir, ec);  // only if empty
    };
    fs::remove(fs::path(out_root) / "sweep.csv", ec);
    fs::remove(fs::path(out_root) / "sweep.jsonl", ec);
    for (const Job& job : jobs) {
      if (g_sweep_stop_requested) break;
      clear_job(job.out_dir);
    }
    // Beyond the grid, only a sweep job's folder: one holding the job's own stdout.jsonl or stderr.txt,
    // which only a sweep writes (review: a user's runs/12345/summary.json is not a sweep's).
    if (earlier_sweep)
      for (const auto& entry : fs::directory_iterator(fs::path(out_root) / "runs", ec)) {
        if (g_sweep_stop_requested) break;
        const std::string name = entry.path().filename().string();
        if (name.size() == 5 &&
            std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::isdigit(c); }) &&
            std::stoul(name) >= jobs.size() && real_folder(entry.path()) &&
            (fs::exists(entry.path() / "stdout.jsonl", ec) || fs::exists(entry.path() / "stderr.txt", ec)))
          clear_job(entry.path());
      }
  }
  std::vector<JobOutcome> outcomes(jobs.size());
  bool interrupted = false;
  std::string cannot_start;  // why a job could not be started: no job starts after it
  if (!o.collect) {
    const std::size_t parallel =
        o.jobs > 0 ? std::size_t(o.jobs) : std::max(1u, std::thread::hardware_concurrency());
    std::map<pid_t, std::size_t> running;
    std::size_t next = 0, done = 0, failed = 0;
    const auto started = std::chrono::steady_clock::now();
    auto elapsed_s = [&] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    };
    draw_progress(0, jobs.size(), 0, 0, 0.0);
    bool children_stopped = false;
    while (done < jobs.size()) {
      if (g_sweep_stop_requested) {
        interrupted = true;
        if (!children_stopped)
          for (const auto& [child, index] : running)
            ::kill(child, SIGTERM);
        children_stopped = true;
        if (running.empty()) break;
      }
      while (!interrupted && !g_sweep_stop_requested && cannot_start.empty() && running.size() < parallel &&
             next < jobs.size()) {
        Job& job = jobs[next];
        fs::create_directories(job.out_dir, ec);
        // The job's stdout (its summary line) and stderr (its one-line message) are kept with its run.
        posix_spawn_file_actions_t files;
        posix_spawn_file_actions_init(&files);
        posix_spawn_file_actions_addopen(&files, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
        posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, (job.out_dir + "/stdout.jsonl").c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_addopen(&files, STDERR_FILENO, (job.out_dir + "/stderr.txt").c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0644);
        std::vector<char*> argv{const_cast<char*>(self.c_str())};
        for (std::string& arg : job.argv)
          argv.push_back(arg.data());
        argv.push_back(nullptr);
        // The job takes SIGINT and SIGTERM as they come (a shell's background sweep would pass them on
        // ignored), so that an interrupt stops it.
        posix_spawnattr_t attributes;
        posix_spawnattr_init(&attributes);
        sigset_t default_signals;
        sigemptyset(&default_signals);
        sigaddset(&default_signals, SIGINT);
        sigaddset(&default_signals, SIGTERM);
        posix_spawnattr_setsigdefault(&attributes, &default_signals);
        posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF);
        pid_t pid = 0;
        const int spawn_error = posix_spawn(&pid, self.c_str(), &files, &attributes, argv.data(), environ);
        posix_spawn_file_actions_destroy(&files);
        posix_spawnattr_destroy(&attributes);
        if (spawn_error) {
          // No job starts after it; those running finish (or an interrupt stops them), and the table says
          // which ran (review: the wait for them took no interrupt, and no table was written).
          cannot_start = "cannot start '" + self + "': " + std::strerror(spawn_error);
          std::fprintf(stderr, "\naumer sweep: %s\n", cannot_start.c_str());
          break;
        }
        outcomes[next].started = true;
        running[pid] = next++;
        draw_progress(done, jobs.size(), failed, running.size(), elapsed_s());
      }
      if (running.empty()) break;
      // Not a blocking wait: an interrupt that arrives just before it would wait for a job's end (no EINTR,
      // the handler has run). A job's end is seen within 20 ms, an interrupt at once or within 20 ms.
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, WNOHANG);
      if (pid == 0) {
        const timespec pause{0, 20000000};
        ::nanosleep(&pause, nullptr);
        continue;
      }
      if (pid < 0) {
        if (errno == EINTR) continue;
        break;
      }
      const auto it = running.find(pid);
      if (it == running.end()) continue;
      JobOutcome& outcome = outcomes[it->second];
      outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      // A job the interrupt reached (the terminal's Ctrl-C reaches the whole process group) is interrupted.
      const bool by_signal = WIFSIGNALED(status) || *outcome.exit_code == 128 + SIGINT;
      outcome.interrupted = (interrupted || g_sweep_stop_requested) && (by_signal || *outcome.exit_code != 0);
      failed += *outcome.exit_code != 0;
      running.erase(it);
      ++done;
      draw_progress(done, jobs.size(), failed, running.size(), elapsed_s());
    }
    std::fprintf(stderr, "\n");
    interrupted = interrupted || g_sweep_stop_requested;
    for (JobOutcome& outcome : outcomes)
      if (!outcome.started) {  // an interrupt, or a job that could not start, leaves a job unstarted
        outcome.interrupted = true;
        outcome.not_run = cannot_start.empty() ? "not run: the sweep was stopped before it"
                                               : "not run: the sweep " + cannot_start;
      }
  }

  std::vector<nlohmann::ordered_json> rows;
  for (const Job& job : jobs)
    rows.push_back(row_of(job, axes, settings, outcomes[job.index]));
  std::ofstream csv(fs::path(out_root) / "sweep.csv"), jsonl(fs::path(out_root) / "sweep.jsonl");
  bool header = true;
  std::size_t ok = 0;
  for (const auto& row : rows) {
    if (header) {
      std::string line;
      for (const auto& [key, value] : row.items())
        line.append(line.empty() ? "" : ",").append(key);
      csv << line << "\n";
      header = false;
    }
    std::string line;
    bool first = true;
    for (const auto& [key, value] : row.items()) {
      line.append(first ? "" : ",").append(csv_cell(value));
      first = false;
    }
    csv << line << "\n";
    jsonl << json_text(row) << "\n";
    std::printf("%s\n", json_text(row).c_str());
    ok += row["ok"].get<bool>();
  }
  csv.close();
  jsonl.close();
  if (!csv || !jsonl) {
    std::fprintf(stderr, "aumer sweep: cannot write the table to '%s'\n", out_root.c_str());
    return 1;
  }
  // Heatmaps over the first two swept axes (a single row when only one is swept).
  std::vector<const Axis*> swept;
  for (const Axis& axis : axes)
    if (axis.values.size() > 1) swept.push_back(&axis);
  if (swept.empty()) {
    std::fprintf(stderr, "aumer sweep: %zu of %zu runs ok; no parameter swept, so no heatmap\n", ok,
                 rows.size());
  } else {
    for (const Metric& metric : kHeatmapMetrics) {
      const std::string path =
          (fs::path(out_root) / (std::string("heatmap_") + metric.column + ".png")).string();
      std::string write_error;
      if (!write_heatmap(rows, *swept[0], swept.size() > 1 ? swept[1] : nullptr, metric, path, write_error)) {
        std::fprintf(stderr, "aumer sweep: cannot write %s\n", write_error.c_str());
        return 1;
      }
    }
    std::fprintf(stderr,
                 "aumer sweep: %zu of %zu runs ok; sweep.csv, sweep.jsonl and heatmaps over %s%s%s in %s\n",
                 ok, rows.size(), swept[0]->column.c_str(), swept.size() > 1 ? " x " : "",
                 swept.size() > 1 ? swept[1]->column.c_str() : "", out_root.c_str());
  }
  if (!cannot_start.empty() && !interrupted) {
    std::fprintf(stderr, "aumer sweep: %s; the table in %s holds the jobs that ran\n", cannot_start.c_str(),
                 out_root.c_str());
    return 1;
  }
  std::size_t finished = 0;
  for (const JobOutcome& outcome : outcomes)
    finished += outcome.started && !outcome.interrupted;
  // An interrupt that stopped nothing (every job had finished) leaves a complete table, and the sweep's own
  // exit code says how its runs went (review: it read "partial", exit 130).
  if (interrupted && finished == rows.size())
    std::fprintf(stderr,
                 "aumer sweep: interrupted, but every job had finished; the table in %s is complete\n",
                 out_root.c_str());
  else if (interrupted) {
    std::fprintf(
        stderr,
        "aumer sweep: interrupted: %zu of %zu jobs finished; the table in %s is partial, the others' "
        "rows read \"interrupted\" or \"not run\"\n",
        finished, rows.size(), out_root.c_str());
    return 130;
  }
  return ok == rows.size() ? 0 : 1;
}

}  // namespace aumer::app
