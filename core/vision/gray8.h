// An 8-bit gray image from any decoded one (pure computation): what the estimators read.
#pragma once

#include <opencv2/core.hpp>

namespace aumer::vision {

// Colour is turned to gray (BGR or BGRA, OpenCV's order). A 16-bit image is read at the bits it uses: a
// machine-vision camera's 10 or 12 bits in a 16-bit file were cut to their high byte (0–15 of 255) and the
// frame refused ("runner lines could not be followed", researcher tryout). The bits are those of its
// 99.9th-percentile value, saturated pixels (65535) left out, so a hot pixel or a clipped lamp does not set
// them (a 12-bit frame with one pixel at 65535 was read as 16-bit and refused, review); they are shifted to
// 8, as OpenCV's own 8-bit read shifts 16, and the few brighter pixels saturate. A dim 16-bit image with a
// bright lamp below 65535 over more than 0.1 % of it is read as 16-bit, as OpenCV reads it. A float image
// (HDR, float TIFF) is taken as 0–1, scaled by 255 and saturated, as OpenCV's 8-bit read of an HDR file does.
// Returns an empty Mat for an empty one.
cv::Mat to_gray8(const cv::Mat& image);

}  // namespace aumer::vision
