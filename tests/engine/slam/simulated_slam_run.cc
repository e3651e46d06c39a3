#include "tests/engine/slam/simulated_slam_run.h"

#include <optional>
#include <vector>

#include "engine/simulation/scene_camera_frames.h"

namespace skinmap {

SimulatedSlamRun run_slam_on(const sim::SimulatedScene& scene, const SlamOptions& options) {
  sim::SceneCameraFrames frames(scene);
  SimulatedSlamRun r;
  r.slam = run_skin_slam(frames, scene.camera(), options, Progress::none());
  std::vector<std::optional<Rigid3>> estimated;
  std::vector<Rigid3> truth;
  for (std::size_t i = 0; i < r.slam.frames.size(); ++i) {
    const SlamFrame& f = r.slam.frames[i];
    r.tracked += f.tracked ? 1 : 0;
    estimated.push_back(f.tracked ? std::optional<Rigid3>(f.camera_from_world.inverse() * scene.camera_from_image())
                                  : std::nullopt);
    truth.push_back(scene.world_from_image(i));
  }
  r.error = *trajectory_error(estimated, truth, !r.slam.metric);
  return r;
}

sim::SimulationOptions limb_sweep(double length_mm) {
  sim::SimulationOptions simulation;
  simulation.seed = 11;
  simulation.surface = sim::SurfaceType::kCylinder;
  simulation.path.length_mm = length_mm;
  return simulation;
}

}  // namespace skinmap
