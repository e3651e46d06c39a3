// Realignment targets: a probe pose stored at one visit (with the camera frame and the
// ultrasound image seen there) that the sonographer returns to at a later visit.
#include <boost/beast/core/detail/base64.hpp>

#include <opencv2/imgcodecs.hpp>

#include "engine/core/error.h"
#include "engine/core/file_util.h"
#include "engine/geometry/rigid3.h"
#include "server/app.h"

namespace skinmap::server {
namespace {

// Stored PNGs (reslices up to a few MB, camera and ultrasound frames) are read whole;
// anything this large in the blob store is not one of them.
constexpr std::uint64_t kMaxImageBytes = 64ull << 20;

nlohmann::json target_to_json(const storage::RealignmentTarget& t) {
  nlohmann::json pose = nlohmann::json::parse(t.pose_json, nullptr, false);
  return {{"id", t.id},
          {"visit_id", t.visit_id},
          {"name", t.name},
          {"T_world_image", pose.is_object() ? pose.value("T_world_image", nlohmann::json()) : nlohmann::json()},
          {"camera_frame_sha256", t.camera_frame_hash},
          {"ultrasound_sha256", t.ultrasound_hash},
          {"created_at", t.created_at}};
}

// A base64 PNG field, decoded and checked to be a readable image.
std::string png_field(const nlohmann::json& body, const std::string& field) {
  if (!body.contains(field) || !body[field].is_string()) {
    throw BadRequest{http::status::bad_request, "bad_field", field + ": required, a base64 PNG"};
  }
  const std::string& text = body[field].get_ref<const std::string&>();
  std::string bytes(boost::beast::detail::base64::decoded_size(text.size()), '\0');
  bytes.resize(boost::beast::detail::base64::decode(bytes.data(), text.data(), text.size()).first);
  static const std::string kPngSignature = "\x89PNG\r\n\x1a\n";
  const std::vector<unsigned char> raw(bytes.begin(), bytes.end());
  if (bytes.compare(0, kPngSignature.size(), kPngSignature) != 0 ||
      cv::imdecode(raw, cv::IMREAD_UNCHANGED).empty()) {
    throw BadRequest{http::status::bad_request, "bad_field", field + ": not a readable base64 PNG"};
  }
  return bytes;
}

StringResponse png_bytes(std::string bytes) {
  StringResponse res{http::status::ok, 11};
  res.set(http::field::content_type, "image/png");
  res.body() = std::move(bytes);
  res.prepare_payload();
  return res;
}

}  // namespace

void add_realignment_routes(App& app) {
  Router& r = app.router;
  r.add(http::verb::post, "/api/v1/visits/{visit_id}/realignment-targets", [&app](RequestContext& c) -> Response {
    const storage::Id visit_id = c.ids.at("visit_id");
    if (!app.store.storage->get_visit(c.clinic_id, visit_id)) return not_found("visit", visit_id);
    const nlohmann::json body = parse_json_object(c.body);
    if (!body.contains("name") || !body["name"].is_string() || body["name"].get<std::string>().empty() ||
        body["name"].get<std::string>().size() > 200) {
      throw BadRequest{http::status::bad_request, "bad_field", "name: required, 1 to 200 characters"};
    }
    if (!body.contains("T_world_image") || !body["T_world_image"].is_array()) {
      throw BadRequest{http::status::bad_request, "bad_field", "T_world_image: required, 16 numbers row-major"};
    }
    std::vector<double> pose;
    for (const auto& v : body["T_world_image"]) {
      if (!v.is_number()) throw BadRequest{http::status::bad_request, "bad_field", "T_world_image: must be numbers"};
      pose.push_back(v.get<double>());
    }
    try {
      Rigid3::from_row_major16(pose, 1e-4);
    } catch (const Error& e) {
      throw BadRequest{http::status::bad_request, "bad_field", std::string("T_world_image: ") + e.what()};
    }
    storage::NewRealignmentTarget t;
    t.visit_id = visit_id;
    t.name = body["name"].get<std::string>();
    t.pose_json = nlohmann::json{{"T_world_image", pose}}.dump();
    t.camera_frame = app.store.blobs->put_bytes(png_field(body, "camera_frame_png"));
    t.ultrasound = app.store.blobs->put_bytes(png_field(body, "ultrasound_png"));
    return json_response(http::status::created, target_to_json(app.store.storage->create_realignment_target(c.clinic_id, t)));
  }).scope = "write";

  r.add(http::verb::get, "/api/v1/visits/{visit_id}/realignment-targets", [&app](RequestContext& c) -> Response {
    const storage::Id visit_id = c.ids.at("visit_id");
    if (!app.store.storage->get_visit(c.clinic_id, visit_id)) return not_found("visit", visit_id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& t : app.store.storage->list_realignment_targets(c.clinic_id, visit_id)) {
      list.push_back(target_to_json(t));
    }
    return json_response(http::status::ok, {{"realignment_targets", list}});
  });

  for (const char* part : {"camera-frame", "ultrasound"}) {
    const bool camera = std::string(part) == "camera-frame";
    r.add(http::verb::get, std::string("/api/v1/realignment-targets/{target_id}/") + part,
          [&app, camera](RequestContext& c) -> Response {
            const storage::Id id = c.ids.at("target_id");
            const auto t = app.store.storage->get_realignment_target(c.clinic_id, id);
            if (!t) return not_found("realignment target", id);
            return png_bytes(read_file_limited(app.store.blobs->path_of(camera ? t->camera_frame_hash : t->ultrasound_hash), kMaxImageBytes));
          });
  }
}

}  // namespace skinmap::server
