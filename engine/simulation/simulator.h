// `skinmap simulate`: a synthetic scan session with ground truth (issue 3).
//
// A SimulatedScene holds one patient (surface, skin texture, marker, phantom: fixed by
// `seed`) and one visit (path, exposure, lighting, gel, noise: varied by `visit`), all
// in the same world frame, and renders any frame on demand; simulate() writes a whole
// session. Everything is deterministic for (options, seed, visit).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "engine/core/progress.h"
#include "engine/io/session.h"
#include "engine/simulation/calibration_recordings.h"
#include "engine/simulation/camera_renderer.h"
#include "engine/simulation/phantom.h"
#include "engine/simulation/probe_hairs.h"
#include "engine/simulation/scale_marker.h"
#include "engine/simulation/skin_texture.h"
#include "engine/simulation/surface.h"
#include "engine/simulation/trajectory.h"
#include "engine/simulation/ultrasound_renderer.h"

namespace skinmap::sim {

struct SimulationOptions {
  std::uint32_t seed = 1;            // the patient: skin, marker, phantom, surface shape
  int visit = 1;                     // 1 = first scan; K > 1 rescans the same patient
  SurfaceType surface = SurfaceType::kPlane;
  double cylinder_radius_mm = 40.0;  // limb radius (thesis-like forearm/leg: 30-50)
  double curved_amplitude_mm = 3.0;  // height-field undulation
  TextureOptions texture;            // natural skin, tone 2, light hair
  bool marker = true;                // print the scale marker near the start
  double marker_size_mm = 3.0;
  TrajectoryOptions path;            // linear, 80 mm at 5 mm/s, 10 fps
  CameraLook camera;                 // exposure level 3
  UltrasoundLook ultrasound;         // 300 x 400 at 0.1 mm
  PhantomOptions phantom;            // 11 x 17 mm cylinder inclusion (1.62 ml), vessel
  bool calibration = false;          // also write calibration/ recordings
  CalibrationOptions calibration_options;
  std::filesystem::path preview;     // contact sheet PNG, or empty
  bool overwrite = false;            // replace an existing session in the output folder
  // Frames rendered at once by simulate() (0: the machine's hardware threads). The
  // files do not depend on it: frames are written in order, each rendered alone.
  int threads = 0;
  // The first bad field ("path.length_mm", "camera.exposure_level"...) or "".
  std::string check() const;
};

// Fixed rig of the thesis (chapter 4): 640x480, fx = fy = 617 px (28 x 21 mm on the
// skin at 27.5 mm), k1 = -0.05; the image plane 42 mm ahead of the camera centre,
// its top edge at the transducer face 27.5 mm below the camera.
CameraModel simulated_camera();
Rigid3 simulated_camera_from_image(const UltrasoundLook& look);

class SimulatedScene {
 public:
  explicit SimulatedScene(const SimulationOptions& options);
  ~SimulatedScene();

  const SimulationOptions& options() const { return options_; }
  std::size_t frame_count() const { return trajectory_->frame_times().size(); }
  double time(std::size_t i) const { return trajectory_->frame_times()[i]; }
  Rigid3 world_from_camera(std::size_t i) const { return trajectory_->world_from_camera(time(i)); }
  Rigid3 world_from_image(std::size_t i) const { return world_from_camera(i) * camera_from_image_; }
  const CameraModel& camera() const { return camera_; }
  const Rigid3& camera_from_image() const { return camera_from_image_; }
  const Surface& surface() const { return *surface_; }
  const Phantom& phantom() const { return *phantom_; }
  const ScaleMarker* marker() const { return options_.marker ? &marker_ : nullptr; }
  const CameraLook& look() const { return look_; }
  // The hairs the transducer moves (texture.probe_moves_hairs), or null.
  const ProbeHairs* probe_hairs() const { return hairs_.get(); }
  const CameraRenderer& camera_renderer() const { return *camera_renderer_; }

  // `exposure_level` 1..4 renders at another level than the visit's (0: the visit's).
  cv::Mat render_camera(std::size_t i, int exposure_level = 0) const;
  cv::Mat render_ultrasound(std::size_t i, cv::Mat* inclusion_mask = nullptr) const;

  // session.json without frames, and ground_truth.json for all frames.
  Session session_header() const;
  GroundTruth ground_truth() const;
  // Memory held by the scene (texture mip pyramid + phantom speckle tiles).
  std::size_t bytes() const;

 private:
  SimulationOptions options_;
  unsigned visit_seed_ = 0;
  CameraModel camera_;
  Rigid3 camera_from_image_;
  CameraLook look_;
  std::unique_ptr<Surface> surface_;
  ScaleMarker marker_;
  MipTexture texture_;
  std::unique_ptr<Phantom> phantom_;
  std::unique_ptr<Trajectory> trajectory_;
  std::unique_ptr<ProbeHairs> hairs_;
  std::unique_ptr<CameraRenderer> camera_renderer_;
  std::unique_ptr<UltrasoundRenderer> ultrasound_renderer_;
};

struct SimulationResult {
  std::size_t frames = 0;
  double seconds = 0.0;         // wall time of frame generation and writing
  std::size_t scene_bytes = 0;  // texture + phantom memory
};

// Writes the session (frames, ground_truth.json, then session.json) to `out_dir`,
// plus calibration/ and the preview when asked. Reports "simulate" progress per frame
// and honours cancellation between frames.
SimulationResult simulate(const SimulationOptions& options, const std::filesystem::path& out_dir,
                          Progress& progress);

// A contact sheet for people: a row of camera frames as recorded, the same after CLAHE
// (the contrast enhancement the thesis applies before SIFT), and the ultrasound frames.
cv::Mat contact_sheet(const std::vector<cv::Mat>& camera_frames, const std::vector<cv::Mat>& ultrasound_frames);

}  // namespace skinmap::sim
