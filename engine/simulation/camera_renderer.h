// The probe camera's view of the skin: ray casting through the distorted lens onto
// the surface, texture filtered by each pixel's footprint widened by defocus, probe
// lighting with vignetting (both move with the probe), the ultrasound gel (a veil of
// light scattered in the film, sharp glints on droplets and bubbles, and defocused
// reflections of the LED in the film's gently rippled surface), motion blur over the
// exposure, and the sensor of a low-cost webcam (thesis 4.1: a USB web camera): a
// Bayer mosaic with shot and read noise at one of the thesis's exposure levels (3.2.1:
// each level doubles the exposure time), white balance, bilinear demosaicing, 12-bit
// quantisation and gamma.
//
// Speed: the geometry (ray hit, skin coordinates, footprint, lighting, glint
// half-vector terms) is smooth over the image, so it is evaluated exactly on a grid
// every kCell pixels and interpolated bilinearly (error ~1e-3 px on these surfaces);
// only the texture, the gel and the noise are per pixel. Cells whose corners miss the
// surface fall back to exact per-pixel ray casting.
#pragma once

#include <functional>

#include <opencv2/core/mat.hpp>

#include "engine/camera/camera_model.h"
#include "engine/geometry/rigid3.h"
#include "engine/simulation/mip_texture.h"

namespace skinmap::sim {

class Surface;
class ProbeHairs;

struct CameraLook {
  int exposure_level = 3;          // 1..4; level 3 is the thesis's working level
  double base_exposure_ms = 2.0;   // exposure time at level 1; doubles per level
  double focus_mm = 27.5;          // focal plane distance
  // Entrance pupil; sets the defocus blur. The thesis (4.1, 8.2.1) found tilts up to
  // about +-20 degrees usable, beyond which skin features blur too much to extract; here
  // a tilt raises the camera by 40 mm x sin(tilt) (8 mm at 12 degrees). Keypoints per
  // frame on a 30 degree tilt sweep (tone 2) by tilt 0-5/5-10/10-15/15-20/20-25 deg:
  // 2470/2460/1970/1130/660 at 0.35 mm, against 2330/1080/520/370/250 at 1 mm, where
  // features were already halved at 5-10 degrees.
  double aperture_mm = 0.35;
  double lens_blur_px = 0.7;       // in-focus blur (diffraction, lens, Bayer demosaicing)
  // Photo-electrons (green pixel) at full scale at level 3: a webcam at the analog gain
  // it needs under the probe's LED, so far below the pixel's full well; red and blue
  // pixels collect less and white balance amplifies them (qe_*).
  double full_well_e = 1400.0;
  double read_noise_e = 7.0;       // readout and ADC at that gain
  double qe_blue = 0.55, qe_red = 0.75;  // relative to green under the LED's spectrum
  double led_power = 1.0;          // relative LED irradiance at the nominal distance
  double led_x_mm = 7.0;           // LED position in the camera frame (z = 0 plane)
  double led_y_mm = -5.0;
  double ambient = 0.15;           // diffuse light scattered inside the housing
  double gel_specular = 0.25;      // strength of glints off gel droplets and bubbles
  double gel_shininess = 400.0;
  double gel_slope = 0.12;         // RMS slope of the droplets' surfaces
  double gel_film_specular = 0.6;  // reflection of the LED in the film's free surface
  double gel_film_slope = 0.02;    // RMS slope of the film's long ripples
  double gel_haze = 0.02;          // light back-scattered inside the film (a veil)
  // Viscous gel does not level out after spreading (water and oil do, which is why
  // the thesis finds them optically better, 3.2): the skin is seen through a lumpy
  // refracting surface, displaced by about thickness (1 - 1/n) slope, and the ray
  // from a skin point leaves the gel elsewhere for each view, so the displacement
  // differs between frames.
  double gel_thickness_mm = 1.0;
  double gel_streak_slope = 0.15;  // RMS slope of the spreading's lumps (~0.3 mm); name kept
  double vignetting = 0.35;        // extra radial fall-off at the image corner
  // What changes between two views of the same skin on a real probe (thesis 3.2 finds
  // only 35-45% of SIFT matches consistent 5 mm apart), each physical and measurable:
  // The gel in view is pushed aside by the sliding probe's housing: its droplets,
  // bubbles and ridges drift over the skin at this fraction of the probe's speed, so
  // their glints and the refraction they cause move against the skin texture.
  double gel_drift = 0.15;
  // The film's free surface re-forms as the gel is squeezed and spread: its ripples
  // decorrelate over about this time (s), moving the LED's reflections.
  double gel_renewal_s = 1.5;
  // Tissue under the skin moves with pulse, breathing and muscle tone: a smooth
  // displacement of the skin (RMS, mm) over wavelengths of 30-120 mm at 0.2-1.2 Hz.
  double skin_motion_mm = 0.04;
  // The LED's beam: radiant intensity cos^m of the angle off its axis (m = 1 is a
  // bare Lambertian die; lensed LEDs are narrower), so the light pool moves with the probe.
  double led_beam_exponent = 2.0;
  // Focus breathing: the webcam's focus hunts around focus_mm by this amplitude (mm)
  // over this period (s) as the distance to the skin changes; with the lens's focal
  // length the image scale changes with it (thin lens), which a fixed K cannot model.
  double focus_breathing_mm = 0.5;
  double focus_breathing_period_s = 3.0;
  double lens_focal_mm = 3.6;
  // Rolling shutter: a webcam's CMOS sensor reads its rows out one after the other
  // over this time (ms, top row first), so each row sees the skin from where the probe
  // was when it was read; hand tremor changes that shear from frame to frame, which no
  // pinhole model explains. 0: a global shutter (all rows at the frame's time).
  double rolling_shutter_ms = 0.0;
  std::string check() const;       // first bad field, or ""
};

class CameraRenderer {
 public:
  // `gel_seed` chooses the gel ripples (fresh gel for every visit); the region the
  // gel covers is the texture's. `hairs` (may be null, else it must outlive the
  // renderer): hairs drawn over the texture as the probe has moved them at each moment.
  CameraRenderer(const CameraModel& camera, const Surface& surface, const MipTexture& texture,
                 const CameraLook& look, unsigned gel_seed, const ProbeHairs* hairs = nullptr);

  // An 8-bit BGR frame. `pose_at(t)` gives world_from_camera at any time: the frame is
  // exposed over [t - e/2, t + e/2]. `noise_seed` makes the sensor noise reproducible.
  // `exposure_level` 1..4 overrides the look's (0: keep it), so one scene can be seen at
  // every level with the same gel and light, as in the thesis's experiment (3.2.1).
  cv::Mat render(const std::function<Rigid3(double)>& pose_at, double t, std::uint64_t noise_seed,
                 int exposure_level = 0) const;

  // Noise-free linear radiance (CV_32FC3, ~[0, 1]) of the view from `world_from_camera`
  // at time `t` (gel, tissue and focus state), without motion blur: what render()
  // integrates. The gel's drift is measured from where `pose_at(0)` views.
  cv::Mat radiance(const Rigid3& world_from_camera, double t = 0.0,
                   const std::function<Rigid3(double)>& pose_at = nullptr) const;

  double exposure_ms(int exposure_level = 0) const;

 private:
  // The view's diffuse radiance with droplet glints (CV_32FC3) and the film's blurred
  // LED reflection (CV_32F, white), before motion blur and the sensor.
  struct Moment;  // the time-varying state of one frame
  Moment moment(const Rigid3& world_from_camera, double t, const std::function<Rigid3(double)>& pose_at) const;
  // `pose_at` (may be null): the path, for a rolling shutter's per-row poses.
  void render_radiance(const Rigid3& world_from_camera, const Moment& m, cv::Mat& diffuse, cv::Mat& film,
                       const std::function<Rigid3(double)>* pose_at = nullptr) const;

  const CameraModel camera_;
  const Surface& surface_;
  const MipTexture& texture_;
  const ProbeHairs* hairs_ = nullptr;
  CameraLook look_;
  struct Node;
  static constexpr int kCell = 8;
  // Exact geometry of one ray: false when it misses the surface.
  bool trace(const Eigen::Matrix3d& R, const Eigen::Vector3d& C, const Eigen::Vector3d& led, const Moment& m,
             const Eigen::Vector3d& dc, double pix_angle, double vignette, Node& node) const;
  void shade(const Node& n, const Moment& m, const MipTexture* hair, float* bgr, float& film_glint) const;
  // Coverage of the moved hairs over the skin the nodes see at moment m.
  MipTexture hair_layer(const std::vector<Node>& nodes, const Moment& m) const;
  Eigen::Vector3d ray(double x, double y, double* pix_angle, double* vignette) const;

  cv::Mat rays_;        // CV_64FC3 unit rays at the grid nodes
  cv::Mat node_angle_;  // CV_64F angle subtended by a pixel at the nodes, rad
  cv::Mat node_vig_;    // CV_64F vignetting at the nodes
  int nodes_x_ = 0, nodes_y_ = 0;
  // Gel slopes in (u, v), CV_32FC(6): droplets and ridges (0, 1), and two independent
  // realisations of the film's ripples (2, 3) and (4, 5) that it blends over time.
  cv::Mat gel_;
  struct Mode {  // one travelling component of the tissue's motion
    double ku, kv, omega, phase, au, av;
  };
  std::vector<Mode> skin_modes_;
  double breathing_phase_ = 0.0;
  double gel_step_ = 0.1;
  double glint_cutoff_ = 0.97, film_cutoff_ = 0.99;
  double film_defocus_px_ = 0.0;  // blur sigma of the LED's virtual image in the film
};

}  // namespace skinmap::sim
