// Skin SLAM on a simulated scene, scored against its ground truth: what the SLAM tests
// that run whole sweeps share.
#pragma once

#include <cstddef>

#include "engine/geometry/trajectory_error.h"
#include "engine/simulation/simulator.h"
#include "engine/slam/skin_slam.h"

namespace skinmap {

struct SimulatedSlamRun {
  SlamResult slam;
  TrajectoryError error;  // ultrasound image poses against the truth (similarity-aligned when not metric)
  std::size_t tracked = 0;
};

SimulatedSlamRun run_slam_on(const sim::SimulatedScene& scene, const SlamOptions& options);

// A realistic linear sweep over a limb (patient 11, the simulator's inter-frame effects on).
sim::SimulationOptions limb_sweep(double length_mm);

}  // namespace skinmap
