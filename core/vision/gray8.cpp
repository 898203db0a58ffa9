// 8-bit gray from any decoded image; see gray8.h.
#include "core/vision/gray8.h"

#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace aumer::vision {

cv::Mat to_gray8(const cv::Mat& image) {
  if (image.empty()) return {};
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  else if (image.channels() == 2)
    cv::extractChannel(image, gray, 0);  // gray and alpha
  else
    gray = image;
  if (gray.depth() == CV_8U) return gray;
  cv::Mat eight_bits;
  if (gray.depth() == CV_16U) {
    std::vector<std::uint32_t> histogram(65536, 0);
    for (int row = 0; row < gray.rows; ++row) {
      const std::uint16_t* in = gray.ptr<std::uint16_t>(row);
      for (int column = 0; column < gray.cols; ++column)
        ++histogram[in[column]];
    }
    // Saturated pixels (65535) say nothing of the bits in use: a lamp a 16-bit sensor clips.
    const double wanted = 0.999 * double(gray.total() - histogram[65535]);
    double cumulative = 0;
    int percentile = 0;
    while (percentile < 65534 && (cumulative += histogram[percentile]) < wanted)
      ++percentile;
    int bits = 8;
    while (bits < 16 && percentile >= (1 << bits))
      ++bits;
    const int shift = bits - 8;
    eight_bits.create(gray.size(), CV_8U);
    for (int row = 0; row < gray.rows; ++row) {
      const std::uint16_t* in = gray.ptr<std::uint16_t>(row);
      std::uint8_t* out = eight_bits.ptr<std::uint8_t>(row);
      for (int column = 0; column < gray.cols; ++column) {
        const unsigned value = unsigned(in[column]) >> shift;
        out[column] = static_cast<std::uint8_t>(value > 255 ? 255 : value);
      }
    }
    return eight_bits;
  }
  const bool floating = gray.depth() == CV_32F || gray.depth() == CV_64F;
  gray.convertTo(eight_bits, CV_8U, floating ? 255.0 : 1.0);
  return eight_bits;
}

}  // namespace aumer::vision
