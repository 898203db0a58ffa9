// Estimate overlay drawing; see overlay.h.
#include "app/console/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace aumer::app {
namespace {

// OpenCV's Hershey fonts draw ASCII only: a reason's "°" and "±" (UTF-8) came out as "??" on the video.
std::string ascii_for_hershey(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 2, "\u00b0") == 0) {
      out += " deg";
      ++i;
    } else if (text.compare(i, 2, "\u00b1") == 0) {
      out += "+/-";
      ++i;
    } else if (static_cast<unsigned char>(text[i]) >= 0x80) {
      // any other multi-byte character: one '?' for the whole sequence, not one per byte
      while (i + 1 < text.size() && (static_cast<unsigned char>(text[i + 1]) & 0xC0) == 0x80)
        ++i;
      out += '?';
    } else {
      out += text[i];
    }
  }
  return out;
}

}  // namespace

cv::Mat draw_estimate_overlay(const cv::Mat& gray, const vision::LevelCamera& level_camera,
                              const vision::PoseEstimate& estimate, bool accepted) {
  const vision::CameraIntrinsics& camera = level_camera.lens();
  cv::Mat canvas;
  cv::cvtColor(gray, canvas, cv::COLOR_GRAY2BGR);
  const double scale = std::max(1.0, camera.width / 320.0);
  const int thickness = static_cast<int>(std::lround(scale));
  if (estimate.ok) {
    // Runner lines drawn through the distorted image as polylines of their normalised lines.
    for (const auto* runner : {&estimate.left, &estimate.right}) {
      const Eigen::Vector3d& l = runner->line;
      const Eigen::Vector2d direction(-l.y(), l.x());
      const Eigen::Vector2d origin = -l.z() * l.head<2>();
      std::vector<cv::Point> points;
      for (double s = -1.5; s <= 1.5; s += 0.02) {
        const Eigen::Vector2d p = level_camera.normalized_to_pixel(origin + s * direction);
        if (p.x() < -camera.width || p.x() > 2 * camera.width || p.y() < -camera.height ||
            p.y() > 2 * camera.height)
          continue;
        points.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
      }
      cv::polylines(canvas, points, false, cv::Scalar(0, 200, 0), thickness, cv::LINE_AA);
    }
    // The hypothetical points of §6.5.3; with the rig's 28° elevation they lie above the frame, so a point
    // outside is marked where it leaves the image, as an arrowhead pointing to it.
    for (const auto& p : {estimate.hypothetical_left_px, estimate.hypothetical_right_px}) {
      const cv::Point at(int(std::lround(p.x())), int(std::lround(p.y())));
      if (at.inside(cv::Rect(0, 0, canvas.cols, canvas.rows))) {
        cv::circle(canvas, at, 4 * thickness, cv::Scalar(0, 140, 255), thickness, cv::LINE_AA);
        continue;
      }
      const cv::Point edge(std::clamp(at.x, 6, canvas.cols - 7), std::clamp(at.y, 6, canvas.rows - 7));
      const cv::Point2d away = cv::Point2d(at - edge) * (1.0 / std::max(1.0, cv::norm(at - edge)));
      const cv::Point tip = edge + cv::Point(int(std::lround(5 * away.x)), int(std::lround(5 * away.y)));
      cv::arrowedLine(canvas, edge - cv::Point(int(std::lround(6 * away.x)), int(std::lround(6 * away.y))),
                      tip, cv::Scalar(0, 140, 255), thickness, cv::LINE_AA, 0, 0.6);
    }
    // The vanishing point usually lies below the image: an arrow from the centre towards it.
    const cv::Point centre(int(camera.cx), int(camera.cy));
    const Eigen::Vector2d to_vp = estimate.vp_px - Eigen::Vector2d(camera.cx, camera.cy);
    const Eigen::Vector2d tip =
        Eigen::Vector2d(camera.cx, camera.cy) + to_vp.normalized() * 0.3 * camera.height;
    cv::arrowedLine(canvas, centre, cv::Point(int(tip.x()), int(tip.y())), cv::Scalar(255, 80, 0), thickness,
                    cv::LINE_AA, 0, 0.2);
  }
  std::string text;
  if (estimate.ok) {
    char pose[160];
    std::snprintf(pose, sizeof pose, "%s heading %+.2f deg  lateral %+.3f m  elev %.2f deg",
                  // Not the thesis' "TRACKING ON", which its console showed while driving autonomously
                  // (listing C.2): this is only whether the search was narrowed around the prediction.
                  !accepted          ? "REJECTED"
                  : estimate.tracked ? "NARROW SEARCH"
                                     : "FULL SEARCH",
                  readout(estimate.heading_rad * 180 / M_PI, 2), readout(estimate.lateral_m, 3),
                  estimate.elevation_rad * 180 / M_PI);
    text = pose;
  } else {
    text = "NO POSE: " + ascii_for_hershey(estimate.error);
  }
  // Never cut at the right edge. A line too wide for the image is split onto two, at the space that makes the
  // wider of them narrowest (a refusal's reason, shrunk onto one, was unreadable at 320 px: an operator
  // tryout); what is still too wide is shrunk to the image's width.
  const double base_font = 0.35 * scale;
  const int avail_px = canvas.cols - 8;
  const auto width_px = [&](const std::string& line, double font) {
    int ignored = 0;
    return cv::getTextSize(line, cv::FONT_HERSHEY_SIMPLEX, font, 3 * thickness, &ignored).width;
  };
  std::vector<std::string> lines{text};
  if (width_px(text, base_font) > avail_px) {
    int widest_px = width_px(text, base_font);  // of the two lines of the best split so far
    for (size_t space = text.find(' '); space != std::string::npos; space = text.find(' ', space + 1)) {
      const std::string first = text.substr(0, space), second = text.substr(space + 1);
      const int widest = std::max(width_px(first, base_font), width_px(second, base_font));
      if (widest < widest_px) {
        widest_px = widest;
        lines = {first, second};
      }
    }
  }
  double font = base_font;
  for (const std::string& line : lines)
    if (width_px(line, font) > avail_px) font *= double(avail_px) / width_px(line, font);
  int baseline = 0;
  const int text_h = cv::getTextSize("Ag", cv::FONT_HERSHEY_SIMPLEX, font, 3 * thickness, &baseline).height;
  // At the bottom, where the thesis' console wrote its status (listing C.2: y = 15 with a bottom-left
  // origin): the top edge is where the hypothetical points' arrows are, and the text hid them (an operator
  // tryout).
  const int line_step_px = text_h + baseline + static_cast<int>(2 * scale);
  int y = canvas.rows - baseline - static_cast<int>(3 * scale) -
          line_step_px * static_cast<int>(lines.size() - 1);
  const cv::Scalar colour = !estimate.ok ? cv::Scalar(0, 0, 255)
                            : accepted   ? cv::Scalar(0, 255, 0)
                                         : cv::Scalar(0, 170, 255);
  for (const std::string& line : lines) {
    cv::putText(canvas, line, cv::Point(4, y), cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0),
                3 * thickness, cv::LINE_AA);
    cv::putText(canvas, line, cv::Point(4, y), cv::FONT_HERSHEY_SIMPLEX, font, colour, thickness,
                cv::LINE_AA);
    y += line_step_px;
  }
  return canvas;
}

}  // namespace aumer::app
