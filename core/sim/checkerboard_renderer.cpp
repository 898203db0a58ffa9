// Checkerboard renderer; see checkerboard_renderer.h.
#include "core/sim/checkerboard_renderer.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace aumer::sim {

cv::Mat render_checkerboard(const vision::CameraIntrinsics& camera, int inner_cols, int inner_rows,
                            double square_m, const CheckerboardView& view, double blur_sigma_px,
                            double noise_sigma, unsigned seed) {
  constexpr int kSub = 3;
  const Eigen::Matrix3d& R = view.board_to_camera;
  const Eigen::Vector3d& t = view.board_origin_in_camera_m;
  const Eigen::Vector3d normal = R.col(2);
  const double plane = normal.dot(t);
  // Board extent: outer squares from −1 to inner+0 squares, then a half-square white margin.
  const double x_min = -1.5 * square_m, x_max = (inner_cols + 0.5) * square_m;
  const double y_min = -1.5 * square_m, y_max = (inner_rows + 0.5) * square_m;
  cv::Mat radiance(camera.height, camera.width, CV_32F);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      double sum = 0;
      for (int j = 0; j < kSub; ++j)
        for (int i = 0; i < kSub; ++i) {
          const Eigen::Vector2d pixel(u - 0.5 + (i + 0.5) / kSub, v - 0.5 + (j + 0.5) / kSub);
          const Eigen::Vector2d q = camera.pixel_to_normalized(pixel);
          const Eigen::Vector3d ray(q.x(), q.y(), 1.0);
          const double denominator = normal.dot(ray);
          double gray = 128.0;
          if (std::abs(denominator) > 1e-9 && plane / denominator > 0) {
            const Eigen::Vector3d on_board = R.transpose() * (plane / denominator * ray - t);
            const double X = on_board.x(), Y = on_board.y();
            if (X >= x_min && X <= x_max && Y >= y_min && Y <= y_max) {
              gray = 235.0;  // margin
              if (X >= -square_m && X < inner_cols * square_m && Y >= -square_m &&
                  Y < inner_rows * square_m) {
                const long cell =
                    static_cast<long>(std::floor(X / square_m)) + static_cast<long>(std::floor(Y / square_m));
                gray = (cell % 2 == 0) ? 20.0 : 235.0;
              }
            }
          }
          sum += gray;
        }
      radiance.at<float>(v, u) = static_cast<float>(sum / (kSub * kSub));
    }
  if (blur_sigma_px > 0) cv::GaussianBlur(radiance, radiance, cv::Size(), blur_sigma_px);
  if (noise_sigma > 0) {
    cv::Mat noise(radiance.size(), CV_32F);
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    radiance += noise;
  }
  cv::Mat image;
  radiance.convertTo(image, CV_8U);
  return image;
}

}  // namespace aumer::sim
