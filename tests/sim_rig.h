// The simulated robot in simulated time for tests and benchmarks of the engine: the product's own
// LockstepRobot (world, in-process firmware board, rendered camera) and Engine, stepped on the simulated
// clock. `advance_world` is the plant's part (physics, firmware, rendering), `engine.step` the engine's, so a
// measured step holds what the engine does, not what the plant simulation costs.
#pragma once

#include <string>

#include "app/engine/engine.h"
#include "app/sim/sim_robot.h"

namespace aumer::test {

struct SimulatedRig {
  explicit SimulatedRig(const app::SimSetup& setup = app::SimSetup::from(app::AumerConfig{}))
      : robot(config, setup), engine(config, robot.board(), robot.camera()) {}
  SimulatedRig(const app::AumerConfig& c, const app::SimSetup& setup)
      : config(c), robot(config, setup), engine(config, robot.board(), robot.camera()) {}
  // Opens the devices and runs one simulated second, and on until the pose is known (at most 3 s: the first
  // pose waits for three roll readings, 1 s at the thesis' 2 Hz camera); returns the time reached.
  // `open_error` says why when the engine could not open.
  std::uint64_t settle() {
    std::uint64_t t = 1000;
    if (!engine.open(t, open_error)) return t;
    for (t += 10000; t < 1000000 || (!engine.snapshot().pose_known && t < 3000000); t += 10000)
      step_to(t);
    return t;
  }
  void advance_world(std::uint64_t t) { robot.advance_to(t); }
  void step_to(std::uint64_t t) {
    advance_world(t);
    engine.step(t);
  }
  vision::VehiclePose pose() const { return robot.pose(); }
  std::string open_error;
  app::AumerConfig config;
  app::LockstepRobot robot;
  app::Engine engine;
};

}  // namespace aumer::test
