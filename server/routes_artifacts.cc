// Artifacts (metadata, download with Range), reslice PNGs (rendered once, then served
// from the reslice cache) and per-patient skin-map lookups.
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/io/metaimage.h"
#include "engine/volume/reslice.h"
#include "server/app.h"

namespace skinmap::server {
namespace {

// Stored PNGs (reslices up to a few MB, camera and ultrasound frames) are read whole;
// anything this large in the blob store is not one of them.
constexpr std::uint64_t kMaxImageBytes = 64ull << 20;

struct ByteRange {
  std::uint64_t first = 0;
  std::uint64_t length = 0;
};

// One "bytes=a-b" range of a file of `size` bytes. nullopt: no usable Range header
// (send the whole file); `unsatisfiable` set: answer 416.
std::optional<ByteRange> parse_range(const std::string& header, std::uint64_t size, bool& unsatisfiable) {
  unsatisfiable = false;
  const std::string prefix = "bytes=";
  if (header.compare(0, prefix.size(), prefix) != 0) return std::nullopt;
  const std::string spec = header.substr(prefix.size());
  if (spec.find(',') != std::string::npos) return std::nullopt;  // multipart ranges: whole file instead
  const std::size_t dash = spec.find('-');
  if (dash == std::string::npos) return std::nullopt;
  const std::string a = spec.substr(0, dash);
  const std::string b = spec.substr(dash + 1);
  auto number = [](const std::string& s, std::uint64_t& out) {
    if (s.empty() || s.size() > 19 || s.find_first_not_of("0123456789") != std::string::npos) return false;
    out = std::stoull(s);
    return true;
  };
  std::uint64_t first = 0;
  std::uint64_t last = 0;
  if (a.empty()) {
    std::uint64_t suffix = 0;
    if (!number(b, suffix)) return std::nullopt;
    if (suffix == 0 || size == 0) {
      unsatisfiable = true;
      return std::nullopt;
    }
    first = suffix >= size ? 0 : size - suffix;
    last = size - 1;
  } else {
    if (!number(a, first)) return std::nullopt;
    if (b.empty()) {
      last = size == 0 ? 0 : size - 1;
    } else if (!number(b, last) || last < first) {
      return std::nullopt;
    }
    if (first >= size) {
      unsatisfiable = true;
      return std::nullopt;
    }
    last = std::min(last, size - 1);
  }
  return ByteRange{first, last - first + 1};
}

Eigen::Vector3d vector_param(const RequestContext& c, const char* name, const Eigen::Vector3d& fallback, bool required) {
  const auto it = c.query.find(name);
  if (it == c.query.end()) {
    if (required) throw BadRequest{http::status::bad_request, "bad_query", std::string(name) + ": required x,y,z (mm)"};
    return fallback;
  }
  double v[3];
  char tail = 0;
  if (std::sscanf(it->second.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &tail) != 3 || !std::isfinite(v[0]) ||
      !std::isfinite(v[1]) || !std::isfinite(v[2])) {
    throw BadRequest{http::status::bad_request, "bad_query", std::string(name) + ": must be three numbers x,y,z"};
  }
  return {v[0], v[1], v[2]};
}

double number_param(const RequestContext& c, const char* name, double fallback, double lo, double hi) {
  const auto it = c.query.find(name);
  if (it == c.query.end()) return fallback;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || *end != '\0' || !(v >= lo && v <= hi)) {
    char why[160];
    std::snprintf(why, sizeof why, "%s: must be a number in [%g, %g]", name, lo, hi);
    throw BadRequest{http::status::bad_request, "bad_query", why};
  }
  return v;
}

StringResponse png_response(std::string bytes, bool hit) {
  StringResponse res{http::status::ok, 11};
  res.set(http::field::content_type, "image/png");
  res.set(http::field::cache_control, "private, max-age=86400");
  res.set("X-Reslice-Cache", hit ? "hit" : "miss");
  res.body() = std::move(bytes);
  res.prepare_payload();
  return res;
}

}  // namespace

void add_artifact_routes(App& app) {
  Router& r = app.router;

  r.add(http::verb::get, "/api/v1/artifacts/{artifact_id}", [&app](RequestContext& c) -> Response {
    const auto a = app.store.storage->get_artifact(c.clinic_id, c.ids.at("artifact_id"));
    if (!a) return not_found("artifact", c.ids.at("artifact_id"));
    return json_response(http::status::ok, artifact_to_json(*a));
  });

  r.add(http::verb::get, "/api/v1/artifacts/{artifact_id}/content", [&app](RequestContext& c) -> Response {
    const auto a = app.store.storage->get_artifact(c.clinic_id, c.ids.at("artifact_id"));
    if (!a) return not_found("artifact", c.ids.at("artifact_id"));
    FileResponse res;
    boost::beast::error_code ec;
    res.body().file.open(app.store.blobs->path_of(a->blob_hash).c_str(), boost::beast::file_mode::scan, ec);
    if (ec) return error_response(http::status::internal_server_error, "missing_blob", "the artifact's bytes are missing");
    const std::uint64_t size = a->size;
    bool unsatisfiable = false;
    std::optional<ByteRange> range;
    if (auto it = c.headers.find(http::field::range); it != c.headers.end()) {
      range = parse_range(std::string(it->value()), size, unsatisfiable);
    }
    if (unsatisfiable) {
      StringResponse bad = error_response(http::status::range_not_satisfiable, "bad_range",
                                          "the range lies outside the artifact's " + std::to_string(size) + " bytes");
      bad.set(http::field::content_range, "bytes */" + std::to_string(size));
      return bad;
    }
    res.result(range ? http::status::partial_content : http::status::ok);
    res.body().offset = range ? range->first : 0;
    res.body().length = range ? range->length : size;
    if (range) {
      res.set(http::field::content_range, "bytes " + std::to_string(range->first) + "-" +
                                              std::to_string(range->first + range->length - 1) + "/" +
                                              std::to_string(size));
    }
    res.set(http::field::content_type, a->media_type);
    res.set(http::field::accept_ranges, "bytes");
    res.set(http::field::etag, "\"" + a->blob_hash + "\"");
    res.set(http::field::content_disposition, "attachment; filename=\"" + a->name + "\"");
    res.prepare_payload();
    return res;
  });

  Route& reslice_route = r.add(http::verb::get, "/api/v1/artifacts/{artifact_id}/reslice", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("artifact_id");
    const auto a = app.store.storage->get_artifact(c.clinic_id, id);
    if (!a) return not_found("artifact", id);
    if (a->kind != "volume") {
      throw BadRequest{http::status::bad_request, "not_a_volume", "artifact " + std::to_string(id) + " is a " + a->kind};
    }
    const Eigen::Vector3d center = vector_param(c, "center", Eigen::Vector3d::Zero(), true);
    const Eigen::Vector3d normal = vector_param(c, "normal", Eigen::Vector3d::UnitZ(), true);
    const Eigen::Vector3d x_axis = vector_param(c, "x_axis", Eigen::Vector3d::UnitX(), false);
    const double pixel_mm = number_param(c, "pixel_mm", 0.2, 0.01, 10);
    const int width = static_cast<int>(number_param(c, "width", 256, 1, 2048));
    const int height = static_cast<int>(number_param(c, "height", 256, 1, 2048));
    char key[400];
    std::snprintf(key, sizeof key, "c=%.6g,%.6g,%.6g;n=%.6g,%.6g,%.6g;x=%.6g,%.6g,%.6g;p=%.6g;w=%d;h=%d", center.x(),
                  center.y(), center.z(), normal.x(), normal.y(), normal.z(), x_axis.x(), x_axis.y(), x_axis.z(),
                  pixel_mm, width, height);
    if (auto hash = app.store.storage->find_reslice(id, key); hash && app.store.blobs->has(*hash)) {
      ++app.metrics.reslice_cache_hits;
      return png_response(read_file_limited(app.store.blobs->path_of(*hash), kMaxImageBytes), true);
    }
    ++app.metrics.reslice_cache_misses;
    ReslicePlane plane;
    try {
      plane = plane_from_normal(center, normal, x_axis, pixel_mm, width, height);
    } catch (const Error& e) {
      throw BadRequest{http::status::bad_request, "bad_plane", e.what()};
    }
    const ResliceOutput out = reslice(*app.volume(a->blob_hash), plane);
    std::vector<unsigned char> png;
    cv::imencode(".png", out.image, png);
    std::string bytes(png.begin(), png.end());
    app.store.storage->put_reslice(id, key, app.store.blobs->put_bytes(bytes));
    return png_response(std::move(bytes), false);
  });
  reslice_route.blocking = true;

  r.add(http::verb::get, "/api/v1/patients/{patient_id}/skin-maps", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("patient_id");
    if (!app.store.storage->get_patient(c.clinic_id, id)) return not_found("patient", id);
    nlohmann::json maps = nlohmann::json::array();
    for (const auto& m : app.store.storage->list_skin_maps(c.clinic_id, id)) {
      maps.push_back({{"id", m.id}, {"visit_id", m.visit_id}, {"job_id", m.job_id}, {"point_count", m.point_count},
                      {"points_sha256", m.points_hash}, {"descriptors_sha256", m.descriptors_hash},
                      {"keyframes", nlohmann::json::parse(m.keyframes_json, nullptr, false)}, {"created_at", m.created_at}});
    }
    nlohmann::json transforms = nlohmann::json::array();
    for (const auto& t : app.store.storage->list_visit_transforms(c.clinic_id, id)) {
      transforms.push_back(visit_transform_to_json(t));
    }
    return json_response(http::status::ok, {{"skin_maps", maps}, {"visit_transforms", transforms}});
  });
}

}  // namespace skinmap::server
