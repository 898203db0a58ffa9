// Estimate overlay drawing; see overlay.h.
#include "app/overlay.h"

#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace aumer::app {

cv::Mat draw_estimate_overlay(const cv::Mat& gray, const vision::CameraIntrinsics& camera,
                              const vision::PoseEstimate& estimate) {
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
        const Eigen::Vector2d p = camera.normalized_to_pixel(origin + s * direction);
        if (p.x() < -camera.width || p.x() > 2 * camera.width || p.y() < -camera.height ||
            p.y() > 2 * camera.height)
          continue;
        points.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
      }
      cv::polylines(canvas, points, false, cv::Scalar(0, 200, 0), thickness, cv::LINE_AA);
    }
    for (const auto& p : {estimate.hypothetical_left_px, estimate.hypothetical_right_px})
      cv::circle(canvas, cv::Point(int(p.x()), int(p.y())), 4 * thickness, cv::Scalar(0, 140, 255), thickness,
                 cv::LINE_AA);
    // The vanishing point usually lies below the image: an arrow from the centre towards it.
    const cv::Point centre(int(camera.cx), int(camera.cy));
    const Eigen::Vector2d to_vp = estimate.vp_px - Eigen::Vector2d(camera.cx, camera.cy);
    const Eigen::Vector2d tip =
        Eigen::Vector2d(camera.cx, camera.cy) + to_vp.normalized() * 0.3 * camera.height;
    cv::arrowedLine(canvas, centre, cv::Point(int(tip.x()), int(tip.y())), cv::Scalar(255, 80, 0), thickness,
                    cv::LINE_AA, 0, 0.2);
  }
  char text[160];
  if (estimate.ok)
    std::snprintf(text, sizeof text, "%s heading %+.2f deg  lateral %+.3f m  elev %.2f",
                  estimate.tracked ? "TRACKING ON" : "SEARCH", estimate.heading_rad * 180 / M_PI,
                  estimate.lateral_m, estimate.elevation_rad * 180 / M_PI);
  else
    std::snprintf(text, sizeof text, "NO POSE: %s", estimate.error.c_str());
  const double font = 0.35 * scale;
  cv::putText(canvas, text, cv::Point(4, int(12 * scale)), cv::FONT_HERSHEY_SIMPLEX, font,
              cv::Scalar(0, 0, 0), 3 * thickness, cv::LINE_AA);
  cv::putText(canvas, text, cv::Point(4, int(12 * scale)), cv::FONT_HERSHEY_SIMPLEX, font,
              estimate.ok ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 0, 255), thickness, cv::LINE_AA);
  return canvas;
}

}  // namespace aumer::app
