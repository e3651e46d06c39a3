#include "engine/simulation/trajectory.h"

#include <cmath>
#include <random>

#include "engine/core/error.h"
#include "engine/simulation/surface.h"

namespace skinmap::sim {
namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
}  // namespace

const char* to_string(PathType type) {
  switch (type) {
    case PathType::kLinear: return "linear";
    case PathType::kTilt: return "tilt";
    case PathType::kRotation: return "rotation";
    case PathType::kFreehand: return "freehand";
    case PathType::kLoop: return "loop";
  }
  return "linear";
}

PathType path_type_from_string(const std::string& name) {
  if (name == "linear") return PathType::kLinear;
  if (name == "tilt") return PathType::kTilt;
  if (name == "rotation") return PathType::kRotation;
  if (name == "freehand") return PathType::kFreehand;
  if (name == "loop") return PathType::kLoop;
  throw Error(ErrorKind::kInvalidArgument, "choose the probe path", "--path",
              "'" + name + "' is not one of linear, tilt, rotation, freehand, loop");
}

std::string TrajectoryOptions::check() const {
  if (!(length_mm >= 1.0 && length_mm <= 1000.0)) return "length_mm";
  if (!(speed_mm_s > 0.1 && speed_mm_s <= 100.0)) return "speed_mm_s";
  if (!(fps > 0.5 && fps <= 200.0)) return "fps";
  if (frames < 0 || frames == 1 || frames > 100000) return "frames";
  if (!(first_baseline_mm >= 0.0 && first_baseline_mm <= 20.0)) return "first_baseline_mm";
  if (!(tilt_deg >= 0.0 && tilt_deg <= 40.0)) return "tilt_deg";
  if (!(rotation_deg >= 0.0 && rotation_deg <= 90.0)) return "rotation_deg";
  if (!(tremor_mm >= 0.0 && tremor_mm <= 2.0)) return "tremor_mm";
  if (!(tremor_deg >= 0.0 && tremor_deg <= 5.0)) return "tremor_deg";
  if (!(compression_mm >= 0.0 && compression_mm <= 5.0)) return "compression_mm";
  if (!start_uv.allFinite() || !std::isfinite(start_yaw_deg)) return "start_uv";
  return "";
}

double Trajectory::Sine::operator()(double t) const { return amplitude * std::sin(omega * t + phase); }

double Trajectory::sines(const std::vector<Sine>& s, double t) const {
  double v = 0.0;
  for (const Sine& x : s) v += x(t);
  return v;
}

Trajectory::Trajectory(const TrajectoryOptions& options, const Surface& surface, Eigen::Vector3d contact_in_camera,
                       unsigned seed)
    : options_(options), surface_(&surface), contact_(std::move(contact_in_camera)) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "plan the probe path", bad, "the value is out of range");
  }
  std::mt19937 rng(seed * 2654435761u + 17u);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  auto sine = [&](double amplitude, double period_lo, double period_hi) {
    const double period = period_lo + (period_hi - period_lo) * uni(rng);
    return Sine{amplitude, 2.0 * kPi / period, 2.0 * kPi * uni(rng)};
  };
  // Physiological tremor: 8-12 Hz, a few incommensurate components per axis.
  for (int axis = 0; axis < 6; ++axis) {
    const double a = axis < 3 ? options.tremor_mm : options.tremor_deg * kDeg;
    for (int k = 0; k < 3; ++k) tremor_[axis].push_back(sine(a / 2.0, 1.0 / 12.0, 1.0 / 8.0));
    tremor_[axis].push_back(sine(a, 1.0, 3.0));  // and slow drift of the hand
  }
  press_ = {sine(0.35 * options.compression_mm, 3.0, 6.0), sine(0.15 * options.compression_mm, 0.8, 1.5)};
  const double T = options.length_mm / options.speed_mm_s;  // duration, s
  switch (options.type) {
    case PathType::kLinear:
      lateral_ = {sine(0.4, T, 2 * T)};
      yaw_ = {sine(1.0 * kDeg, T, 2 * T)};
      break;
    case PathType::kTilt:
      pitch_ = {Sine{options.tilt_deg * kDeg, 2.0 * kPi / std::max(4.0, T / 1.5), 2.0 * kPi * uni(rng)}};
      lateral_ = {sine(0.4, T, 2 * T)};
      break;
    case PathType::kRotation:
      yaw_ = {Sine{options.rotation_deg * kDeg, 2.0 * kPi / std::max(4.0, T), 2.0 * kPi * uni(rng)}};
      lateral_ = {sine(0.6, T, 2 * T)};
      break;
    case PathType::kFreehand:
      lateral_ = {sine(4.0, 12.0, 18.0), sine(1.5, 4.0, 6.0)};
      yaw_ = {sine(8.0 * kDeg, 8.0, 14.0), sine(2.5 * kDeg, 2.5, 4.0)};
      pitch_ = {sine(5.0 * kDeg, 6.0, 10.0)};
      roll_ = {sine(3.0 * kDeg, 5.0, 9.0)};
      speed_ = {sine(0.2, 3.0, 6.0)};  // relative speed variation
      break;
    case PathType::kLoop:
      speed_ = {sine(0.1, 3.0, 6.0)};
      break;
  }
  // Frame times: frame 1 comes once the probe has moved first_baseline_mm.
  const double dt = 1.0 / options.fps;
  const double step = options.speed_mm_s * dt;
  const int n = options.frames > 0
                    ? options.frames
                    : 2 + static_cast<int>(std::max(0.0, options.length_mm - options.first_baseline_mm) / step);
  times_.reserve(static_cast<std::size_t>(n));
  times_.push_back(0.0);
  const double t1 = std::max(dt, options.first_baseline_mm / options.speed_mm_s);
  for (int i = 1; i < n; ++i) times_.push_back(std::round((t1 + (i - 1) * dt) * 1e6) / 1e6);
}

double Trajectory::compression_mm(double t) const {
  return std::max(0.0, options_.compression_mm + sines(press_, t));
}

Rigid3 Trajectory::world_from_camera(double t) const {
  // Distance travelled: the integral of speed * (1 + variation); the variation's
  // integral is taken analytically.
  double s = options_.speed_mm_s * t;
  for (const Sine& v : speed_) {
    s += options_.speed_mm_s * v.amplitude / v.omega * (std::cos(v.phase) - std::cos(v.omega * t + v.phase));
  }
  const double yaw = options_.start_yaw_deg * kDeg + sines(yaw_, t) - (yaw_.empty() ? 0.0 : sines(yaw_, 0.0));
  const double lateral = sines(lateral_, t) - sines(lateral_, 0.0);
  const double y0 = options_.start_yaw_deg * kDeg;
  // Travel along the starting heading, so the yaw swing of a rotation path turns the
  // probe without steering it off the path.
  double along = s, across = lateral;
  if (options_.type == PathType::kLoop) {  // round a circle to the left of the heading
    const double radius = options_.length_mm / (2.0 * kPi);
    along = radius * std::sin(s / radius);
    across = radius * (1.0 - std::cos(s / radius)) + lateral;
  }
  const double u = options_.start_uv.x() + along * std::cos(y0) - across * std::sin(y0);
  const double v = options_.start_uv.y() + along * std::sin(y0) + across * std::cos(y0);

  const Eigen::Vector3d n = surface_->normal(u, v);
  const Eigen::Vector3d tu = surface_->tangent_u(u, v);
  const Eigen::Vector3d y_axis = Eigen::AngleAxisd(yaw, n) * tu;
  Eigen::Matrix3d base;
  base.col(0) = y_axis.cross(n);
  base.col(1) = y_axis;
  base.col(2) = n;
  const Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(sines(pitch_, t) + sines(tremor_[3], t), Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(sines(roll_, t) + sines(tremor_[4], t), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(sines(tremor_[5], t), Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  const Eigen::Matrix3d R = base * tilt;
  const Eigen::Vector3d tremor(sines(tremor_[0], t), sines(tremor_[1], t), sines(tremor_[2], t));
  const Eigen::Vector3d contact = surface_->point(u, v) + n * compression_mm(t) + base * tremor;
  const Eigen::Vector3d centre = contact - R * contact_;
  Rigid3 pose;
  pose.rotation = Eigen::Quaterniond(R).normalized();
  pose.translation = centre;
  return pose;
}

}  // namespace skinmap::sim
