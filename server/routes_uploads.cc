// Resumable uploads: POST declares size and SHA-256, PUTs append chunks at
// Upload-Offset (the body streams to disk), GET tells the offset to resume from.
#include <fstream>

#include "server/app.h"
#include "server/upload_finalize.h"
#include "storage/sha256.h"
#include "storage/sqlite_db.h"

namespace fs = std::filesystem;

namespace skinmap::server {
namespace {

UploadTarget refuse(StringResponse response) {
  UploadTarget t;
  t.refusal = std::move(response);
  return t;
}

}  // namespace

void add_upload_routes(App& app) {
  Router& r = app.router;

  r.add(http::verb::post, "/api/v1/visits/{visit_id}/uploads", [&app](RequestContext& c) -> Response {
    const nlohmann::json body = parse_json_object(c.body);
    if (!body.contains("size") || !body["size"].is_number_unsigned() || body["size"].get<std::uint64_t>() == 0) {
      throw BadRequest{http::status::bad_request, "bad_field", "size: required positive integer (bytes)"};
    }
    if (!body.contains("sha256") || !body["sha256"].is_string() || !storage::is_sha256_hex(body["sha256"].get<std::string>())) {
      throw BadRequest{http::status::bad_request, "bad_field", "sha256: required, 64 lowercase hex digits"};
    }
    storage::NewUpload up;
    up.visit_id = c.ids.at("visit_id");
    up.declared_size = body["size"];
    up.declared_sha256 = body["sha256"];
    if (body.contains("filename")) {
      if (!body["filename"].is_string() || body["filename"].get<std::string>().size() > 255) {
        throw BadRequest{http::status::bad_request, "bad_field", "filename: string of at most 255 characters"};
      }
      up.filename = body["filename"];
    }
    if (body.contains("then_queue") && !body["then_queue"].is_null()) {
      if (!body["then_queue"].is_string() || app.jobs->kind(body["then_queue"].get<std::string>()) == nullptr) {
        throw BadRequest{http::status::bad_request, "bad_field", "then_queue: must name a job kind (reconstruct)"};
      }
      up.then_queue = body["then_queue"].get<std::string>();
    }
    if (up.declared_size > app.options.max_upload_bytes) {
      return error_response(http::status::payload_too_large, "too_large",
                            "size " + std::to_string(up.declared_size) + " exceeds this server's limit of " +
                                std::to_string(app.options.max_upload_bytes) + " bytes");
    }
    if (!app.store.storage->get_visit(c.clinic_id, up.visit_id)) return not_found("visit", up.visit_id);
    const storage::Upload upload = app.store.storage->create_upload(c.clinic_id, up);
    std::ofstream(app.upload_part_path(upload.id), std::ios::binary | std::ios::trunc);
    nlohmann::json out = upload_to_json(upload, 0);
    out["max_chunk_bytes"] = app.options.max_chunk_bytes;
    return json_response(http::status::created, out);
  }).scope = "write";

  r.add(http::verb::get, "/api/v1/uploads/{upload_id}", [&app](RequestContext& c) -> Response {
    const auto u = app.store.storage->get_upload(c.clinic_id, c.ids.at("upload_id"));
    if (!u) return not_found("upload", c.ids.at("upload_id"));
    nlohmann::json out = upload_to_json(*u, upload_offset(app, *u));
    out["max_chunk_bytes"] = app.options.max_chunk_bytes;
    return json_response(http::status::ok, out);
  });

  Route& put = r.add(http::verb::put, "/api/v1/uploads/{upload_id}", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("upload_id");
    const auto u = app.store.storage->get_upload(c.clinic_id, id);
    if (!u) return not_found("upload", id);
    app.metrics.upload_bytes += c.body_bytes;
    const std::uint64_t offset = upload_offset(app, *u);
    app.store.storage->record_upload_progress(id, offset);
    if (offset < u->declared_size) {
      nlohmann::json out = upload_to_json(*u, offset);
      out["max_chunk_bytes"] = app.options.max_chunk_bytes;
      return json_response(http::status::ok, out);
    }
    storage::Upload complete = *u;
    complete.received_bytes = offset;
    return finalize_upload(app, complete);
  });
  put.scope = "write";
  put.blocking = true;
  put.body = BodyKind::kUploadFile;
  put.prepare = [&app](RequestContext& c) -> UploadTarget {
    const storage::Id id = c.ids.at("upload_id");
    const auto u = app.store.storage->get_upload(c.clinic_id, id);
    if (!u) return refuse(not_found("upload", id));
    if (u->state != "receiving") {
      return refuse(error_response(http::status::conflict, "not_receiving", "upload " + std::to_string(id) + " is " + u->state,
                                   {{"state", u->state}}));
    }
    const auto length_it = c.headers.find(http::field::content_length);
    if (length_it == c.headers.end()) {
      return refuse(error_response(http::status::length_required, "length_required",
                                   "a chunk needs Content-Length (chunked transfer encoding is not accepted)"));
    }
    std::uint64_t length = 0;
    std::uint64_t claimed = 0;
    try {
      length = std::stoull(std::string(length_it->value()));
      const auto offset_it = c.headers.find("Upload-Offset");
      if (offset_it == c.headers.end()) throw std::invalid_argument("missing");
      claimed = std::stoull(std::string(offset_it->value()));
    } catch (...) {
      return refuse(error_response(http::status::bad_request, "bad_header", "Upload-Offset: required non-negative integer"));
    }
    if (length > app.options.max_chunk_bytes) {
      return refuse(error_response(http::status::payload_too_large, "too_large",
                                   "a chunk may hold at most " + std::to_string(app.options.max_chunk_bytes) + " bytes"));
    }
    if (!app.lock_upload(id)) {
      return refuse(error_response(http::status::conflict, "busy", "another request is writing to this upload"));
    }
    const std::uint64_t offset = upload_offset(app, *u);
    auto release = [&app, id] { app.unlock_upload(id); };
    if (claimed != offset) {
      release();
      return refuse(error_response(http::status::conflict, "offset_mismatch",
                                   "Upload-Offset is " + std::to_string(claimed) + " but the upload holds " +
                                       std::to_string(offset) + " bytes; resume from there",
                                   {{"offset", offset}}));
    }
    if (offset + length > u->declared_size) {
      release();
      return refuse(error_response(http::status::payload_too_large, "too_large",
                                   "the chunk would take the upload past its declared size of " +
                                       std::to_string(u->declared_size) + " bytes"));
    }
    UploadTarget t;
    t.release = release;
    if (length > 0) {
      t.file = app.upload_part_path(id);
      if (!fs::exists(t.file)) std::ofstream(t.file, std::ios::binary);
    }
    return t;
  };
}

}  // namespace skinmap::server
