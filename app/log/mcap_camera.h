// The camera source `mcap:FILE`: a session log's images (/camera/image), delivered at the engine steps that
// first received them in the logged run (/aumer/vision's step_us) with their capture stamps, so the engine —
// the default or the thesis estimator — runs again on the logged frames (the thesis re-ran videoCeiling.avi,
// §7.2). Logged as PNG (camera.log_png) the frames are the very ones; as JPEG, their decoded approximations.
#pragma once

#include <memory>
#include <string>

#include "hal/camera.h"

namespace aumer::app {

// `from_first_frame`: the frames come at their logged intervals from the first grab (a replay on the real
// clock, whose origin is not the log's); otherwise at exactly their logged steps (the simulated clock, which
// starts where the logged session's did).
std::unique_ptr<hal::Camera> make_mcap_camera(const std::string& path,
                                              const vision::CameraIntrinsics& intrinsics,
                                              bool from_first_frame);

}  // namespace aumer::app
