// An 8-bit gray image from any decoded one (pure computation): what the estimators read.
#pragma once

#include <opencv2/core.hpp>

namespace aumer::vision {

// Colour is turned to gray (BGR or BGRA, OpenCV's order). A 16-bit image is read at the bits it uses: a
// machine-vision camera's 10 or 12 bits in a 16-bit file were cut to their high byte (0–15 of 255) and the
// frame refused ("runner lines could not be followed", researcher tryout). The bits are those of its
// 99.9th-percentile value, so a hot pixel does not set them (a 12-bit frame with one pixel at 65535 was read
// as 16-bit and refused, review); they are shifted to 8, as OpenCV's own 8-bit read shifts 16, and the few
// brighter pixels saturate. A float image (HDR, float TIFF) is taken as 0–1, scaled by 255 and saturated,
// as OpenCV's 8-bit read of an HDR file does. Returns an empty Mat for an empty one.
cv::Mat to_gray8(const cv::Mat& image);

}  // namespace aumer::vision
