#include "engine/simulation/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <random>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "engine/core/error.h"
#include "engine/io/session_write.h"

namespace skinmap::sim {
namespace {

// Region of skin (and so of texture) a session may see: fixed by the patient options
// alone, never by the visit, so every visit looks at the same skin.
TextureRegion patient_region(const SimulationOptions& o) {
  return {o.path.start_uv.x() - 42.0 - 30.0, o.path.start_uv.y() - 40.0, o.path.start_uv.x() + o.path.length_mm + 30.0,
          o.path.start_uv.y() + 40.0};
}

unsigned visit_seed(std::uint32_t seed, int visit) {
  std::uint64_t x = (static_cast<std::uint64_t>(seed) << 20) ^ static_cast<std::uint64_t>(visit) * 0x9E3779B97F4A7C15ull;
  x ^= x >> 29;
  x *= 0xbf58476d1ce4e5b9ull;
  x ^= x >> 32;
  return static_cast<unsigned>(x);
}

// Skin (u, v) bounds of everything the camera sees over the path: the image border's
// rays at every frame and half a frame interval either side, widened by what reaches a
// pixel from beside its ray (gel refraction, defocus and scattering blur, hairs).
std::optional<TextureRegion> seen_region(const CameraModel& camera, const Surface& surface, const Trajectory& path) {
  std::vector<Eigen::Vector3d> rays;
  constexpr int kSteps = 8;
  for (int k = 0; k <= kSteps; ++k) {
    const double fx = (camera.width() - 1.0) * k / kSteps, fy = (camera.height() - 1.0) * k / kSteps;
    for (const Eigen::Vector2d& px : {Eigen::Vector2d(fx, 0), Eigen::Vector2d(fx, camera.height() - 1.0),
                                      Eigen::Vector2d(0, fy), Eigen::Vector2d(camera.width() - 1.0, fy)}) {
      rays.push_back(camera.unproject(px));
    }
  }
  TextureRegion r{1e18, 1e18, -1e18, -1e18};
  bool any = false;
  const std::vector<double>& times = path.frame_times();
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double dt = i + 1 < times.size() ? times[i + 1] - times[i] : 0.1;
    for (const double t : {times[i] - dt / 2, times[i], times[i] + dt / 2}) {
      const Rigid3 pose = path.world_from_camera(t);
      for (const Eigen::Vector3d& ray : rays) {
        const Eigen::Vector3d d = pose.rotate(ray);
        const auto hit = surface.intersect(pose.translation, d);
        if (!hit) continue;
        const Eigen::Vector2d uv = surface.uv(pose.translation + *hit * d);
        r.u0 = std::min(r.u0, uv.x());
        r.v0 = std::min(r.v0, uv.y());
        r.u1 = std::max(r.u1, uv.x());
        r.v1 = std::max(r.v1, uv.y());
        any = true;
      }
    }
  }
  if (!any) return std::nullopt;
  constexpr double kMargin = 3.0;
  return TextureRegion{r.u0 - kMargin, r.v0 - kMargin, r.u1 + kMargin, r.v1 + kMargin};
}

std::string iso_date(int visit) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "2026-01-%02dT10:00:00Z", std::clamp(visit, 1, 28));
  return buf;
}

}  // namespace

std::string SimulationOptions::check() const {
  if (visit < 1 || visit > 1000) return "visit";
  if (!(cylinder_radius_mm >= 20 && cylinder_radius_mm <= 200)) return "cylinder_radius_mm";
  if (!(curved_amplitude_mm >= 0 && curved_amplitude_mm <= 10)) return "curved_amplitude_mm";
  if (!(marker_size_mm >= 0.5 && marker_size_mm <= 8)) return "marker_size_mm";
  if (threads < 0 || threads > 256) return "threads";
  if (const std::string b = texture.check(); !b.empty()) return "texture." + b;
  if (const std::string b = path.check(); !b.empty()) return "path." + b;
  if (const std::string b = camera.check(); !b.empty()) return "camera." + b;
  if (const std::string b = ultrasound.check(); !b.empty()) return "ultrasound." + b;
  if (const std::string b = phantom.check(); !b.empty()) return "phantom." + b;
  if (calibration) {
    if (const std::string b = calibration_options.check(); !b.empty()) return "calibration_options." + b;
  }
  return "";
}

CameraModel simulated_camera() {
  return CameraModel::from_k({617.0, 0.0, 320.0, 0.0, 617.0, 240.0, 0.0, 0.0, 1.0}, {-0.05, 0.0, 0.0, 0.0, 0.0}, 640,
                             480);
}

Rigid3 simulated_camera_from_image(const UltrasoundLook& look) {
  const double half = (look.width - 1) * look.spacing_mm / 2.0;
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return Rigid3::from_rotation_matrix(R, Eigen::Vector3d(-half, 42.0, 27.5));
}

SimulatedScene::SimulatedScene(const SimulationOptions& options)
    : options_(options), camera_(simulated_camera()) {
  if (const std::string bad = options.check(); !bad.empty()) {
    throw Error(ErrorKind::kInvalidArgument, "set up the simulation", bad, "the value is out of range");
  }
  visit_seed_ = options.visit == 1 ? options.seed : visit_seed(options.seed, options.visit);
  camera_from_image_ = simulated_camera_from_image(options.ultrasound);
  const TextureRegion region = patient_region(options);
  switch (options.surface) {
    case SurfaceType::kPlane: surface_ = std::make_unique<Surface>(Surface::plane()); break;
    case SurfaceType::kCylinder: surface_ = std::make_unique<Surface>(Surface::cylinder(options.cylinder_radius_mm)); break;
    case SurfaceType::kCurved:
      surface_ = std::make_unique<Surface>(
          Surface::curved(options.curved_amplitude_mm, options.seed, region.u0, region.u1, region.v0, region.v1));
      break;
  }
  // The marker where the first frames see it: 5 mm ahead of the first view's centre.
  std::mt19937 patient(options.seed * 31u + 5u);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  marker_.size_mm = options.marker_size_mm;
  marker_.satellite_mm = options.marker_size_mm / 3.0;
  marker_.satellite_offset_mm = options.marker_size_mm;
  marker_.center_uv = Eigen::Vector2d(options.path.start_uv.x() - 42.0 + 5.0 + uni(patient),
                                      options.path.start_uv.y() + 3.0 * uni(patient));
  marker_.rotation_deg = 30.0 * uni(patient);
  // The phantom does not depend on the skin texture: build both at once, so the
  // serial parts of each (drawing, tile transposition) overlap.
  auto phantom = std::async(std::launch::async, [this, &options] {
    return std::make_unique<Phantom>(
        *surface_, options.phantom,
        Eigen::Vector2d(options.path.start_uv.x() + options.path.length_mm / 2.0, options.path.start_uv.y()),
        options.seed);
  });

  // The visit: its own path start, heading, exposure, lighting and gel.
  TrajectoryOptions path = options.path;
  look_ = options.camera;
  if (options.visit > 1) {
    std::mt19937 v(visit_seed_);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    path.start_uv += Eigen::Vector2d(3.0 * u(v), 3.0 * u(v));
    path.start_yaw_deg += 10.0 * u(v);
    static const int kExposureStep[4] = {0, -1, 1, 0};
    look_.exposure_level = std::clamp(look_.exposure_level + kExposureStep[options.visit % 4], 1, 4);
    const double a = 3.14159265358979 * u(v);
    const double r = std::hypot(look_.led_x_mm, look_.led_y_mm);
    look_.led_x_mm = r * std::cos(a);
    look_.led_y_mm = r * std::sin(a);
    look_.led_power *= 1.0 + 0.2 * u(v);
    look_.ambient = std::max(0.0, look_.ambient * (1.0 + 0.4 * u(v)));
  }
  const Eigen::Vector3d contact =
      camera_from_image_ * Eigen::Vector3d((options.ultrasound.width - 1) * options.ultrasound.spacing_mm / 2.0, 0, 0);
  trajectory_ = std::make_unique<Trajectory>(path, *surface_, contact, visit_seed_);
  // The skin is position-defined (make_skin_texture), so only what this visit's camera
  // sees needs making (the patient's whole region if no view meets the surface).
  const std::optional<TextureRegion> seen = seen_region(camera_, *surface_, *trajectory_);
  texture_ = make_skin_texture(options.texture, seen.value_or(region), options.seed,
                               options_.marker ? &marker_ : nullptr);
  phantom_ = phantom.get();
  if (options.texture.probe_moves_hairs && options.texture.kind == TextureKind::kNatural &&
      options.texture.hairs_per_cm2 > 0) {
    // The face of the linear transducer: as wide as its image, 8 mm in elevation.
    TransducerFace face;
    face.centre = contact;
    face.half_x = (options.ultrasound.width - 1) * options.ultrasound.spacing_mm / 2.0;
    const Trajectory& tr = *trajectory_;
    hairs_ = std::make_unique<ProbeHairs>(skin_hairs(options.texture, seen.value_or(region), options.seed), *surface_,
                                          face, [&tr](double t) { return tr.world_from_camera(t); },
                                          trajectory_->frame_times().back() + 0.1);
  }
  camera_renderer_ = std::make_unique<CameraRenderer>(camera_, *surface_, texture_, look_, visit_seed_, hairs_.get());
  ultrasound_renderer_ = std::make_unique<UltrasoundRenderer>(*phantom_, options.ultrasound);
}

SimulatedScene::~SimulatedScene() = default;

cv::Mat SimulatedScene::render_camera(std::size_t i, int exposure_level) const {
  const Trajectory& tr = *trajectory_;
  return camera_renderer_->render([&tr](double t) { return tr.world_from_camera(t); }, time(i),
                                  (static_cast<std::uint64_t>(visit_seed_) << 24) + i, exposure_level);
}

cv::Mat SimulatedScene::render_ultrasound(std::size_t i, cv::Mat* inclusion_mask) const {
  return ultrasound_renderer_->render(world_from_image(i), (static_cast<std::uint64_t>(visit_seed_) << 24) + i + 1,
                                      inclusion_mask);
}

std::size_t SimulatedScene::bytes() const { return texture_.bytes() + phantom_->bytes(); }

Session SimulatedScene::session_header() const {
  Session s;
  s.session_id = "sim-" + std::to_string(options_.seed) + "-visit" + std::to_string(options_.visit);
  s.patient_id = "synthetic-" + std::to_string(options_.seed);
  s.body_site = options_.surface == SurfaceType::kCylinder ? "lower-leg"
                : options_.surface == SurfaceType::kCurved ? "back"
                                                           : "abdomen";
  s.acquired_at = iso_date(options_.visit);
  s.camera.width = camera_.width();
  s.camera.height = camera_.height();
  s.camera.K = camera_.k_row_major9();
  s.camera.distortion.assign(camera_.distortion().begin(), camera_.distortion().end());
  s.ultrasound.width = options_.ultrasound.width;
  s.ultrasound.height = options_.ultrasound.height;
  s.ultrasound.spacing_mm = {options_.ultrasound.spacing_mm, options_.ultrasound.spacing_mm};
  s.ultrasound.T_camera_image = camera_from_image_.to_row_major16();
  if (options_.marker) s.marker = MarkerBlock{"square", options_.marker_size_mm};
  return s;
}

GroundTruth SimulatedScene::ground_truth() const {
  GroundTruth g;
  nlohmann::json distances = nlohmann::json::array();
  double dmin = 1e9, dmax = 0;
  for (std::size_t i = 0; i < frame_count(); ++i) {
    const Rigid3 wc = world_from_camera(i);
    g.world_from_camera.push_back(wc);
    g.world_from_image.push_back(wc * camera_from_image_);
    const Eigen::Vector3d axis = wc.rotate(Eigen::Vector3d::UnitZ());
    const double d = surface_->intersect(wc.translation, axis).value_or(-1.0);
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
    distances.push_back(std::round(d * 1e4) / 1e4);
  }
  g.inclusions = nlohmann::json::array({phantom_->inclusion().to_json()});
  nlohmann::json& e = g.extra;
  e["vessels"] = nlohmann::json::array({phantom_->vessel().to_json()});
  e["surface"] = surface_->to_json();
  if (options_.marker) e["marker"] = marker_.to_json(*surface_);
  e["camera_skin_distance_mm"] = {{"min", dmin}, {"max", dmax}, {"per_frame", distances}};
  e["world_seed"] = options_.seed;
  e["seed"] = visit_seed_;
  e["visit"] = options_.visit;
  const char* kinds[] = {"natural", "artificial", "file"};
  e["texture"] = {{"kind", kinds[static_cast<int>(options_.texture.kind)]}, {"tone", options_.texture.tone},
                  {"hairs_per_cm2", options_.texture.hairs_per_cm2}, {"texel_mm", options_.texture.texel_mm}};
  if (hairs_) e["texture"]["probe_moves_hairs"] = true;
  if (options_.texture.kind == TextureKind::kFile) {
    e["texture"]["file"] = options_.texture.file;
    e["texture"]["width_mm"] = options_.texture.file_width_mm;
  }
  e["path"] = {{"type", to_string(options_.path.type)}, {"length_mm", options_.path.length_mm},
               {"speed_mm_s", options_.path.speed_mm_s}, {"fps", options_.path.fps}};
  e["camera_look"] = {{"exposure_level", look_.exposure_level}, {"exposure_ms", camera_renderer_->exposure_ms()},
                      {"focus_mm", look_.focus_mm}, {"aperture_mm", look_.aperture_mm},
                      {"led_mm", {look_.led_x_mm, look_.led_y_mm, 0.0}}};
  e["generator"] = "skinmap simulate 0.1";
  return g;
}

namespace {

// Renders a scene's frames on `workers` threads, each frame whole on one thread, and
// hands them to `write` in order on the calling thread. At most `workers` + 1 frames
// are rendered ahead of the one being written, so memory stays bounded whatever the
// session's length. A worker's exception, or one from `write`, stops the others and
// is rethrown here.
class FramePipeline {
 public:
  struct Frame {
    cv::Mat camera, ultrasound;
  };

  FramePipeline(const SimulatedScene& scene, int workers) : scene_(scene), window_(static_cast<std::size_t>(workers) + 1) {
    for (int k = 0; k < workers; ++k) threads_.emplace_back([this] { work(); });
  }
  ~FramePipeline() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    for (std::thread& t : threads_) t.join();
  }

  // Frame i once rendered (frames must be taken in order, 0, 1, ...).
  Frame take(std::size_t i) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [&] { return failure_ || ready_.count(i) > 0; });
    if (failure_) std::rethrow_exception(failure_);
    Frame f = std::move(ready_[i]);
    ready_.erase(i);
    written_ = i + 1;
    lock.unlock();
    changed_.notify_all();
    return f;
  }

 private:
  void work() {
    for (;;) {
      std::size_t i = 0;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return stop_ || failure_ || next_ >= scene_.frame_count() || next_ < written_ + window_; });
        if (stop_ || failure_ || next_ >= scene_.frame_count()) return;
        i = next_++;
      }
      Frame f;
      try {
        f.camera = scene_.render_camera(i);
        f.ultrasound = scene_.render_ultrasound(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        if (!failure_) failure_ = std::current_exception();
        changed_.notify_all();
        return;
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ready_.emplace(i, std::move(f));
      }
      changed_.notify_all();
    }
  }

  const SimulatedScene& scene_;
  const std::size_t window_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::size_t next_ = 0, written_ = 0;
  std::map<std::size_t, Frame> ready_;
  std::exception_ptr failure_;
  bool stop_ = false;
  std::vector<std::thread> threads_;
};

int worker_count(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 64u));
}

}  // namespace

SimulationResult simulate(const SimulationOptions& options, const std::filesystem::path& out_dir, Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  SimulatedScene scene(options);
  SessionWriter writer(out_dir, scene.session_header(), options.overwrite);
  const std::size_t n = scene.frame_count();
  std::vector<cv::Mat> sheet_camera, sheet_us;
  const std::size_t sheet_every = std::max<std::size_t>(1, (n + 3) / 4);
  progress.begin("simulate", static_cast<std::int64_t>(n));
  {
    // Frames render in parallel while this thread encodes and writes them in order.
    FramePipeline frames(scene, worker_count(options.threads));
    for (std::size_t i = 0; i < n; ++i) {
      progress.check_cancelled();
      FramePipeline::Frame f = frames.take(i);
      writer.add_frame(scene.time(i), f.camera, f.ultrasound);
      if (!options.preview.empty() && i % sheet_every == 0 && sheet_camera.size() < 4) {
        sheet_camera.push_back(f.camera);
        sheet_us.push_back(f.ultrasound);
      }
      progress.advance();
    }
  }
  progress.end();
  GroundTruth truth = scene.ground_truth();
  if (options.calibration) {
    progress.begin("calibration recordings", 1);
    truth.extra["calibration"] = write_calibration_recordings(out_dir, scene.camera(), scene.camera_from_image(),
                                                              options.calibration_options, options.seed);
    progress.advance();
    progress.end();
  }
  writer.set_ground_truth(std::move(truth));
  writer.finish();
  if (!options.preview.empty()) write_png(options.preview, contact_sheet(sheet_camera, sheet_us));
  SimulationResult result;
  result.frames = n;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.scene_bytes = scene.bytes();
  return result;
}

cv::Mat contact_sheet(const std::vector<cv::Mat>& camera_frames, const std::vector<cv::Mat>& ultrasound_frames) {
  const int cw = 320, ch = 240, uw = 180, uh = 240;
  const int cols = static_cast<int>(std::max(camera_frames.size(), ultrasound_frames.size()));
  cv::Mat sheet(3 * ch, std::max(1, cols) * cw, CV_8UC3, cv::Scalar(32, 32, 32));
  const cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(3.0, cv::Size(8, 8));
  for (int i = 0; i < cols; ++i) {
    if (static_cast<std::size_t>(i) < camera_frames.size()) {
      cv::Mat small, grey, enhanced, enhanced_bgr;
      cv::resize(camera_frames[static_cast<std::size_t>(i)], small, cv::Size(cw, ch), 0, 0, cv::INTER_AREA);
      small.copyTo(sheet(cv::Rect(i * cw, 0, cw, ch)));
      cv::cvtColor(camera_frames[static_cast<std::size_t>(i)], grey, cv::COLOR_BGR2GRAY);
      clahe->apply(grey, enhanced);
      cv::resize(enhanced, enhanced, cv::Size(cw, ch), 0, 0, cv::INTER_AREA);
      cv::cvtColor(enhanced, enhanced_bgr, cv::COLOR_GRAY2BGR);
      enhanced_bgr.copyTo(sheet(cv::Rect(i * cw, ch, cw, ch)));
    }
    if (static_cast<std::size_t>(i) < ultrasound_frames.size()) {
      cv::Mat small, bgr;
      cv::resize(ultrasound_frames[static_cast<std::size_t>(i)], small, cv::Size(uw, uh), 0, 0, cv::INTER_AREA);
      cv::cvtColor(small, bgr, cv::COLOR_GRAY2BGR);
      bgr.copyTo(sheet(cv::Rect(i * cw + (cw - uw) / 2, 2 * ch, uw, uh)));
    }
  }
  return sheet;
}

}  // namespace skinmap::sim
