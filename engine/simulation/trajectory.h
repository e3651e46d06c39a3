// Probe trajectories over the skin: where the probe is at any time, continuously (so
// the renderer can integrate motion blur over the exposure).
//
// The path is driven by the transducer's contact point (the top centre of the
// ultrasound image), which slides over the skin in skin coordinates (u, v); the probe
// stands on the skin normal there, turned by a yaw about the normal and tilted about
// the transducer line (fanning) and across it (rocking), and pressed `compression`
// mm into the skin. The camera rides on the probe at the fixed calibration offset.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"

namespace skinmap::sim {

class Surface;

// kLoop: the probe slides once round a circle of circumference length_mm without
// turning and ends where it began, so the camera comes back over skin mapped long
// before by another way (what loop closure is for).
enum class PathType { kLinear, kTilt, kRotation, kFreehand, kLoop };

const char* to_string(PathType type);
PathType path_type_from_string(const std::string& name);  // throws kInvalidArgument

struct TrajectoryOptions {
  PathType type = PathType::kLinear;
  double length_mm = 80.0;        // contact-point travel over the session (thesis: 60-120 mm)
  double speed_mm_s = 5.0;        // mean sliding speed
  double fps = 10.0;              // frame rate after the first pair
  int frames = 0;                 // 0: as many as length_mm needs
  double first_baseline_mm = 4.0;  // travel between frames 0 and 1, so two-view init is well posed
  Eigen::Vector2d start_uv{42.0, 0.0};  // contact point at t = 0
  double start_yaw_deg = 0.0;
  double tilt_deg = 12.0;          // amplitude of the tilt path's fanning
  double rotation_deg = 25.0;      // amplitude of the rotation path's yaw swing
  double tremor_mm = 0.06;         // hand tremor (8-12 Hz), translation amplitude
  double tremor_deg = 0.15;        // and rotation amplitude
  double compression_mm = 0.4;     // mean probe indentation; varies by +-50%
  std::string check() const;       // first bad field, or ""
};

class Trajectory {
 public:
  // `contact_in_camera` is the transducer contact point in the camera frame (from
  // T_camera_image). Deterministic for `seed`.
  Trajectory(const TrajectoryOptions& options, const Surface& surface, Eigen::Vector3d contact_in_camera,
             unsigned seed);

  const std::vector<double>& frame_times() const { return times_; }
  Rigid3 world_from_camera(double t) const;
  double compression_mm(double t) const;

 private:
  struct Sine {
    double amplitude, omega, phase;
    double operator()(double t) const;
  };
  double sines(const std::vector<Sine>& s, double t) const;

  TrajectoryOptions options_;
  const Surface* surface_;
  Eigen::Vector3d contact_;
  std::vector<double> times_;
  std::vector<Sine> tremor_[6];
  std::vector<Sine> lateral_, yaw_, pitch_, roll_, speed_, press_;
};

}  // namespace skinmap::sim
