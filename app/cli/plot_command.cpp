// `aumer plot DIR`: the figures of thesis §7.3 from an `aumer sim` run — trajectory.png (lateral position
// along the corridor: truth, the fusion schemes and the EKF, as Figs. 7.1–7.2 and 7.4–7.6) and heading.png
// (Fig. 7.3).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/input_file.h"
#include "app/log/json_text.h"

namespace aumer::app {
namespace {

struct Series {
  std::string label;
  std::vector<double> values;
  cv::Scalar colour;
};

// A heading series made continuous: a step of more than 180° between samples (the wrap at ±180°) is taken
// as the short way round, so a run near 180° is drawn as a line about 180°, not as vertical strokes between
// the top and the bottom of the chart (researcher tryout). The first sample keeps its reported value.
void unwrap_degrees(std::vector<double>& values_deg) {
  double offset_deg = 0.0, last_deg = NAN;
  for (double& v : values_deg) {
    if (!std::isfinite(v)) continue;
    if (std::isfinite(last_deg)) offset_deg -= 360.0 * std::round((v + offset_deg - last_deg) / 360.0);
    v += offset_deg;
    last_deg = v;
  }
}

// A line chart: y along the horizontal axis (metres along the corridor), the series vertically.
cv::Mat chart(const std::string& title, const std::string& unit, const std::vector<double>& along,
              const std::vector<Series>& series) {
  const int W = 1000, H = 520, left = 80, right = 20, top = 40, bottom = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 1e30, hi = -1e30;
  for (const auto& s : series)
    for (double v : s.values)
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  if (!(hi > lo)) hi = lo + 1;
  const double pad = 0.05 * (hi - lo);
  lo -= pad, hi += pad;
  // The span of the run, whichever way it went: a run along −Y (set down facing back) ends below its start,
  // and from front to back its axis read 0.0 throughout, its curves drawn off the chart (researcher tryout).
  double y0 = INFINITY, y1 = -INFINITY;
  for (double a : along)
    if (std::isfinite(a)) y0 = std::min(y0, a), y1 = std::max(y1, a);
  if (!(y1 > y0)) y1 = y0 + 1e-6;
  auto px = [&](double a, double v) {
    return cv::Point(int(left + (a - y0) / (y1 - y0) * (W - left - right)),
                     int(top + (hi - v) / (hi - lo) * (H - top - bottom)));
  };
  cv::rectangle(img, {left, top}, {W - right, H - bottom}, cv::Scalar(0, 0, 0));
  // Labels with the decimals their step needs: a heading between 180.00° and 180.15° read "180" at every
  // line, a 2 m run's 0.5 m marks "0.0" (researcher tryout).
  auto decimals_for = [](double step) { return std::clamp(int(std::ceil(-std::log10(step))) + 1, 0, 6); };
  const int value_decimals = decimals_for((hi - lo) / 4), along_decimals = decimals_for((y1 - y0) / 4);
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + k * (hi - lo) / 4;
    char text[32];
    std::snprintf(text, sizeof text, "%.*f", value_decimals, v);
    cv::putText(img, text, {5, px(y0, v).y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    cv::line(img, {left, px(y0, v).y}, {W - right, px(y0, v).y}, cv::Scalar(225, 225, 225));
    const double a = y0 + k * (y1 - y0) / 4;
    std::snprintf(text, sizeof text, "%.*f", along_decimals, a);
    cv::putText(img, text, {px(a, lo).x - 10, H - bottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "y along the corridor (m);  vertical: " + unit, {left, H - 12}, cv::FONT_HERSHEY_SIMPLEX,
              0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int legend_y = top + 18;
  for (const auto& s : series) {
    std::vector<cv::Point> points;
    for (size_t i = 0; i < s.values.size() && i < along.size(); ++i)
      if (std::isfinite(s.values[i])) points.push_back(px(along[i], s.values[i]));
    cv::polylines(img, points, false, s.colour, 2, cv::LINE_AA);
    cv::line(img, {W - right - 230, legend_y - 4}, {W - right - 200, legend_y - 4}, s.colour, 2);
    cv::putText(img, s.label, {W - right - 192, legend_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    legend_y += 18;
  }
  return img;
}

}  // namespace

int run_plot(const std::string& dir) {
  const std::filesystem::path path = std::filesystem::path(dir) / "trajectory.csv";
  std::string text, error;
  if (!read_input_file(path.string(), kMaxDataFileBytes, text, error)) {
    std::fprintf(stderr, "aumer plot: %s (run aumer sim --out %s first)\n", error.c_str(), dir.c_str());
    return 2;
  }
  std::istringstream file(text);
  std::string line;
  if (!std::getline(file, line)) {
    std::fprintf(stderr, "aumer plot: %s is empty (run aumer sim --out %s first)\n", path.c_str(),
                 dir.c_str());
    return 2;
  }
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string name; std::getline(header, name, ',');)
    names.push_back(name);
  // The columns it plots by, named when the header lacks them (a CLI audit: a file of "garbage" read "no
  // rows with a finite true pose").
  for (const char* needed : {"y_true_m", "x_true_m", "heading_true_deg"})
    if (std::find(names.begin(), names.end(), needed) == names.end()) {
      std::fprintf(stderr, "aumer plot: %s: its header has no column '%s' (not an aumer sim trajectory?)\n",
                   path.c_str(), needed);
      return 2;
    }
  // A run killed while writing (SIGTERM, a full disk) leaves its last row cut: that row alone is left out,
  // and said; a cut row before the end is a damaged file (a CLI audit: the whole run was refused).
  const bool last_row_unended = !text.empty() && text.back() != '\n';
  // Every row whole and every cell a number ("nan" where a source had none): a cut-off last row or a cell of
  // garbage is named, not plotted as a zero (CLI review: a truncated file and rows of nan gave "ok").
  std::map<std::string, std::vector<double>> columns;
  for (int number = 2; std::getline(file, line); ++number) {
    if (last_row_unended && file.peek() == std::char_traits<char>::eof()) {
      std::fprintf(stderr,
                   "aumer plot: %s:%d: the last row is cut short (no end of line: a run stopped while "
                   "writing): plotted without it\n",
                   path.c_str(), number);
      break;
    }
    std::stringstream row(line);
    std::string cell;
    std::size_t count = 0;
    for (; std::getline(row, cell, ','); ++count) {
      char* end = nullptr;
      const double value = cell == "nan" ? NAN : std::strtod(cell.c_str(), &end);
      if (cell != "nan" && (cell.empty() || end != cell.c_str() + cell.size())) {
        std::fprintf(stderr, "aumer plot: %s:%d: '%s' is not a number\n", path.c_str(), number, cell.c_str());
        return 2;
      }
      if (count < names.size()) columns[names[count]].push_back(value);
    }
    if (count != names.size()) {
      std::fprintf(stderr, "aumer plot: %s:%d: %zu of %zu columns (a cut-off file?)\n", path.c_str(), number,
                   count, names.size());
      return 2;
    }
  }
  std::size_t plottable = 0;
  for (std::size_t i = 0; i < columns["y_true_m"].size(); ++i)
    plottable += std::isfinite(columns["y_true_m"][i]) && std::isfinite(columns["x_true_m"][i]) &&
                 std::isfinite(columns["heading_true_deg"][i]);
  if (plottable < 2) {
    std::fprintf(
        stderr, "aumer plot: %s has no rows with a finite true pose (y_true_m, x_true_m, heading_true_deg)\n",
        path.c_str());
    return 2;
  }
  auto series = [&](const std::string& column, const std::string& label, cv::Scalar colour,
                    double scale = 1.0) {
    Series s{label, columns[column], colour};
    for (double& v : s.values)
      v *= scale;
    return s;
  };
  const auto& along = columns["y_true_m"];
  const std::vector<Series> lateral = {
      series("x_true_m", "true", {0, 0, 0}, 1000), series("x_enc_m", "encoders", {0, 0, 220}, 1000),
      series("x_enc_heading_m", "enc + heading", {0, 160, 0}, 1000),
      series("x_enc_heading_lateral_m", "enc + heading + lateral", {200, 120, 0}, 1000),
      series("x_ekf_m", "EKF", {200, 0, 200}, 1000)};
  std::vector<Series> heading = {series("heading_true_deg", "true", {0, 0, 0}),
                                 series("heading_vision_deg", "vision", {0, 160, 0}),
                                 series("heading_enc_deg", "encoders", {0, 0, 220}),
                                 series("heading_vel_deg", "velocity sensors", {0, 140, 255}),
                                 series("heading_ekf_deg", "EKF", {200, 0, 200})};
  for (Series& s : heading)
    unwrap_degrees(s.values);
  const auto out = std::filesystem::path(dir);
  if (!write_image_file((out / "trajectory.png").string(),
                        chart("Lateral position", "x (mm)", along, lateral), error) ||
      !write_image_file((out / "heading.png").string(),
                        chart("Heading", "degrees, continuous through +-180", along, heading), error)) {
    // A file that cannot be written whole (a full disk) fails the run, on stderr and stdout.
    std::fprintf(stderr, "aumer plot: cannot write %s\n", error.c_str());
    nlohmann::ordered_json failure;
    failure["ok"] = false;
    failure["dir"] = dir;
    failure["error"] = "cannot write " + error;
    std::cout << json_text(failure) << "\n";
    return 1;
  }
  nlohmann::ordered_json summary;
  summary["ok"] = true;
  summary["dir"] = dir;
  summary["rows"] = along.size();
  summary["files"] = {(out / "trajectory.png").string(), (out / "heading.png").string()};
  std::cout << json_text(summary) << "\n";
  return 0;
}

}  // namespace aumer::app
