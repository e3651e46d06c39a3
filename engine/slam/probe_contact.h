// The probe touches the skin: the transducer face, the ultrasound image's top edge, lies
// on the skin, pressed in by an amount that varies a little. The camera sees skin 40 mm
// beside the face, so on a sweep it maps the skin the face slides over (before or after
// the face is there). Camera-only SLAM cannot see a slow rotation about the image's
// lateral axis that bends map and path together (the skin under the camera stays right,
// the face, 40 mm away, sinks into or lifts off the mapped skin: 2.6 mm on a 60 mm
// plane sweep); the contact term in a global adjustment measures exactly that.
// Needs metric units (the marker's scale): the face's place in the camera is in mm.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "engine/geometry/rigid3.h"
#include "engine/slam/bundle_adjustment.h"
#include "engine/slam/skin_map.h"

namespace ceres {
class LossFunction;
}

namespace skinmap {

struct ProbeContactOptions {
  // Off by default. bench_slam, same run, drift per 10 mm without -> with: lower-leg scan
  // 0.844 -> 0.680, dark-skin freehand 0.255 -> 0.112, tattoo 0.122 -> 0.103, rotation
  // 0.542 -> 0.520, but plane 0.341 -> 0.446, cylinder 0.429 -> 0.438, tilt 0.184 ->
  // 0.226. On the plane the early keyframes' faces lie over skin mapped at the sweep's
  // end, 1 mm off after the drift, and the adjustment tilts those keyframes (their tilt
  // about the lateral axis is what one view determines worst) rather than unbend the
  // chain; a global adjustment over non-rigid skin also costs drift by itself (0.40 on
  // the plane with the contact's weight near zero; slam_options.h). Over more patients
  // (seeds 8-11, README) it helped on 9 of 11 sweeps, mean -10% with the bench's.
  bool enabled = false;
  // Spread of the face's depth in the skin between keyframes (mm): the sonographer's
  // pressure varies (the simulator's by +-0.2 mm about 0.4 mm). Its mean is unknown and
  // estimated, so a drift that offsets every site alike is taken up by it, not corrected
  // (a 50 mm plane sweep: 1.56 mm for the simulator's 0.4).
  double sigma_mm = 0.3;
  // Contact residuals beyond this many sigma weigh linearly (a press, a lifted edge).
  double huber_sigmas = 2.0;
  // Mapped skin around the contact point: points within radius_mm of it along the skin
  // and max_height_mm across it (the map's error there is what is measured).
  double radius_mm = 2.0;
  double max_height_mm = 5.0;
  // Fewer keyframes over mapped skin: the path never brought the face over the camera's
  // skin (tilt and rotation about the face), so nothing is adjusted.
  int min_sites = 5;

  std::string check() const;
};

// The transducer face's centre in the camera frame: the ultrasound image's top centre,
// pixel ((width - 1) / 2, 0) at spacing_x_mm (the session format's image frame).
Eigen::Vector3d transducer_face_centre(const Rigid3& camera_from_image, int image_width, double spacing_x_mm);

constexpr int kContactPoints = 8;

// One keyframe whose contact point lies over mapped skin: the nearest map points along
// the skin, and the skin's normal there (unit, towards the camera).
struct ContactSite {
  int keyframe = -1;
  std::array<int, kContactPoints> points{};
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

// `contact_in_camera`: the face's centre in the camera frame (mm; the map must be in mm).
// A site needs kContactPoints points around the contact point, their mean within half
// the radius of it along the skin (so the face is over the skin, not beside its edge).
std::vector<ContactSite> find_contact_sites(const SkinMap& map, const Eigen::Vector3d& contact_in_camera,
                                            const ProbeContactOptions& options);

// Signed depth of each site's contact point below its skin (mm; positive: pressed in).
std::vector<double> contact_depths(const SkinMap& map, const Eigen::Vector3d& contact_in_camera,
                                   const std::vector<ContactSite>& sites);

// The contact residuals for a whole-map bundle adjustment (keyframe 0 held): (depth -
// mean depth) / sigma per site, the mean depth one more unknown, and the map's scale held
// (the distance from keyframe 0 to the farthest keyframe kept).
class ProbeContactTerms : public BundleTerms {
 public:
  ProbeContactTerms(std::vector<ContactSite> sites, const Eigen::Vector3d& contact_in_camera,
                    const ProbeContactOptions& options, double initial_depth_mm);
  ~ProbeContactTerms() override;
  void add_to(ceres::Problem& problem, std::map<int, std::array<double, 6>>& cameras,
              std::map<int, Eigen::Vector3d>& points) override;
  double depth_mm() const { return depth_mm_; }
  int used_sites() const { return used_; }

 private:
  std::vector<ContactSite> sites_;
  Eigen::Vector3d contact_;
  ProbeContactOptions options_;
  std::unique_ptr<ceres::LossFunction> loss_;  // the adjustment's problem does not own losses
  double depth_mm_;
  int used_ = 0;
};

}  // namespace skinmap
