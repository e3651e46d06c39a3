#include "engine/slam/probe_contact.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>

namespace skinmap {

std::string ProbeContactOptions::check() const {
  if (!(sigma_mm > 0.0)) return "sigma_mm must be positive";
  if (!(huber_sigmas > 0.0)) return "huber_sigmas must be positive";
  if (!(radius_mm > 0.0)) return "radius_mm must be positive";
  if (!(max_height_mm > 0.0)) return "max_height_mm must be positive";
  if (min_sites < 1) return "min_sites must be at least 1";
  return {};
}

namespace {

// The contact point's depth below the plane through the points' mean with the site's
// normal; the camera is camera_from_world as angle-axis and translation.
struct ContactDepthCost {
  template <typename T>
  bool operator()(const T* camera, const T* depth, const T* p0, const T* p1, const T* p2, const T* p3, const T* p4,
                  const T* p5, const T* p6, const T* p7, T* residual) const {
    // world = R^T (camera - t): rotate by the negated angle-axis.
    const T minus_aa[3] = {-camera[0], -camera[1], -camera[2]};
    const T offset[3] = {T(contact.x()) - camera[3], T(contact.y()) - camera[4], T(contact.z()) - camera[5]};
    T world[3];
    ceres::AngleAxisRotatePoint(minus_aa, offset, world);
    const T* points[kContactPoints] = {p0, p1, p2, p3, p4, p5, p6, p7};
    T height = T(0);
    for (int a = 0; a < 3; ++a) {
      T mean = T(0);
      for (const T* p : points) mean += p[a];
      mean /= T(kContactPoints);
      height += T(normal[a]) * (world[a] - mean);
    }
    // The normal points to the camera: a face pressed in lies below the skin.
    residual[0] = (-height - depth[0]) / T(sigma);
    return true;
  }

  Eigen::Vector3d contact;
  Eigen::Vector3d normal;
  double sigma;
};

// The adjustment's scale is a gauge the reprojections leave free, and the contact terms
// would use it: a map shrunk towards keyframe 0 brings every face to the same depth. The
// distance from keyframe 0 (held fixed) to the farthest keyframe's centre keeps its value.
struct CentreDistanceCost {
  template <typename T>
  bool operator()(const T* camera, T* residual) const {
    const T minus_aa[3] = {-camera[0], -camera[1], -camera[2]};
    const T minus_t[3] = {-camera[3], -camera[4], -camera[5]};
    T centre[3];
    ceres::AngleAxisRotatePoint(minus_aa, minus_t, centre);
    T sq = T(0);
    for (int a = 0; a < 3; ++a) sq += (centre[a] - T(anchor[a])) * (centre[a] - T(anchor[a]));
    residual[0] = (ceres::sqrt(sq) - T(distance)) / T(1e-4 * distance);
    return true;
  }

  Eigen::Vector3d anchor;
  double distance;
};

Eigen::Vector3d centre_of(const std::array<double, 6>& camera) {
  const double minus_aa[3] = {-camera[0], -camera[1], -camera[2]};
  const double minus_t[3] = {-camera[3], -camera[4], -camera[5]};
  Eigen::Vector3d centre;
  ceres::AngleAxisRotatePoint(minus_aa, minus_t, centre.data());
  return centre;
}

Eigen::Vector3d contact_in_world(const Rigid3& camera_from_world, const Eigen::Vector3d& contact_in_camera) {
  return camera_from_world.inverse() * contact_in_camera;
}

}  // namespace

Eigen::Vector3d transducer_face_centre(const Rigid3& camera_from_image, int image_width, double spacing_x_mm) {
  return camera_from_image * Eigen::Vector3d(0.5 * (image_width - 1) * spacing_x_mm, 0.0, 0.0);
}

std::vector<ContactSite> find_contact_sites(const SkinMap& map, const Eigen::Vector3d& contact_in_camera,
                                            const ProbeContactOptions& options) {
  std::vector<ContactSite> sites;
  for (int k = 0; k < map.keyframe_count(); ++k) {
    const Rigid3& pose = map.keyframe(k).camera_from_world;
    const Eigen::Vector3d X = contact_in_world(pose, contact_in_camera);
    // The camera's viewing axis stands in for the normal while choosing the points.
    const Eigen::Vector3d axis = pose.rotation_matrix().transpose().col(2);
    std::vector<std::pair<double, int>> near;
    for (int p = 0; p < map.point_count(); ++p) {
      const MapPoint& point = map.point(p);
      if (!point.valid) continue;
      const Eigen::Vector3d d = point.position - X;
      const double height = d.dot(axis);
      if (std::abs(height) > options.max_height_mm) continue;
      const double along = (d - height * axis).norm();
      if (along <= options.radius_mm) near.emplace_back(along, p);
    }
    if (static_cast<int>(near.size()) < kContactPoints) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& [along, p] : near) mean += map.point(p).position;
    mean /= static_cast<double>(near.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const auto& [along, p] : near) {
      const Eigen::Vector3d d = map.point(p).position - mean;
      scatter += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    Eigen::Vector3d normal = eigen.eigenvectors().col(0);
    if (normal.dot(axis) > 0.0) normal = -normal;
    std::partial_sort(near.begin(), near.begin() + kContactPoints, near.end());
    ContactSite site;
    site.keyframe = k;
    site.normal = normal;
    Eigen::Vector3d nearest_mean = Eigen::Vector3d::Zero();
    for (int i = 0; i < kContactPoints; ++i) {
      site.points[static_cast<std::size_t>(i)] = near[static_cast<std::size_t>(i)].second;
      nearest_mean += map.point(site.points[static_cast<std::size_t>(i)]).position / kContactPoints;
    }
    const Eigen::Vector3d off = nearest_mean - X;
    if ((off - off.dot(normal) * normal).norm() > 0.5 * options.radius_mm) continue;
    sites.push_back(site);
  }
  return sites;
}

std::vector<double> contact_depths(const SkinMap& map, const Eigen::Vector3d& contact_in_camera,
                                   const std::vector<ContactSite>& sites) {
  std::vector<double> depths;
  for (const ContactSite& site : sites) {
    const Eigen::Vector3d X = contact_in_world(map.keyframe(site.keyframe).camera_from_world, contact_in_camera);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int p : site.points) mean += map.point(p).position / kContactPoints;
    depths.push_back(-site.normal.dot(X - mean));
  }
  return depths;
}

ProbeContactTerms::ProbeContactTerms(std::vector<ContactSite> sites, const Eigen::Vector3d& contact_in_camera,
                                     const ProbeContactOptions& options, double initial_depth_mm)
    : sites_(std::move(sites)),
      contact_(contact_in_camera),
      options_(options),
      loss_(std::make_unique<ceres::HuberLoss>(options.huber_sigmas)),
      depth_mm_(initial_depth_mm) {}

ProbeContactTerms::~ProbeContactTerms() = default;

void ProbeContactTerms::add_to(ceres::Problem& problem, std::map<int, std::array<double, 6>>& cameras,
                               std::map<int, Eigen::Vector3d>& points) {
  // Keyframe 0 holds the gauge in a whole-map adjustment; without it in the problem the
  // scale cannot be pinned, and nothing is added.
  const auto first = cameras.find(0);
  if (first == cameras.end()) return;
  const Eigen::Vector3d anchor = centre_of(first->second);
  std::array<double, 6>* farthest = nullptr;
  double distance = 0.0;
  for (auto& [k, camera] : cameras) {
    const double d = (centre_of(camera) - anchor).norm();
    if (d > distance) {
      distance = d;
      farthest = &camera;
    }
  }
  if (farthest == nullptr || !(distance > 0.0)) return;
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<CentreDistanceCost, 1, 6>(new CentreDistanceCost{anchor, distance}), nullptr,
      farthest->data());
  for (const ContactSite& site : sites_) {
    const auto camera = cameras.find(site.keyframe);
    if (camera == cameras.end()) continue;
    std::array<double*, kContactPoints> blocks{};
    bool all = true;
    for (int i = 0; i < kContactPoints; ++i) {
      const auto p = points.find(site.points[static_cast<std::size_t>(i)]);
      if (p == points.end()) {
        all = false;
        break;
      }
      blocks[static_cast<std::size_t>(i)] = p->second.data();
    }
    if (!all) continue;
    auto* cost = new ceres::AutoDiffCostFunction<ContactDepthCost, 1, 6, 1, 3, 3, 3, 3, 3, 3, 3, 3>(
        new ContactDepthCost{contact_, site.normal, options_.sigma_mm});
    problem.AddResidualBlock(cost, loss_.get(), camera->second.data(), &depth_mm_, blocks[0], blocks[1], blocks[2], blocks[3],
                             blocks[4], blocks[5], blocks[6], blocks[7]);
    ++used_;
  }
}

}  // namespace skinmap
