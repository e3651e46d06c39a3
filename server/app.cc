#include "server/app.h"

#include <algorithm>
#include <thread>

#include "engine/io/metaimage.h"
#include "server/job_kinds.h"
#include "storage/api_token.h"

namespace skinmap::server {
namespace {

int threads_per_job(const ServerOptions& o) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::max(1, cores / o.job_workers);
}

}  // namespace

App::App(ServerOptions opts, storage::EmbeddedStore s)
    : options(std::move(opts)),
      store(std::move(s)),
      limiter(options.rate_per_s, options.rate_burst),
      ws_tickets(std::chrono::seconds(options.ws_ticket_ttl_s)),
      blocking(static_cast<std::size_t>(options.blocking_threads)) {
  jobs = std::make_unique<JobRunner>(*store.storage, *store.jobs, *store.blobs, store.data_dir / "work", hub,
                                     options.job_workers, threads_per_job(options));
  jobs->register_kind(reconstruct_job_kind());
  jobs->register_kind(relocalize_job_kind());
  add_record_routes(*this);
  add_upload_routes(*this);
  add_job_routes(*this);
  add_artifact_routes(*this);
  add_cross_visit_routes(*this);
  add_realignment_routes(*this);
}

App::~App() {
  jobs->stop();
  blocking.join();
}

std::optional<storage::TokenGrant> App::authenticate(const http::fields& headers) {
  const auto it = headers.find(http::field::authorization);
  if (it == headers.end()) return std::nullopt;
  const std::string value(it->value());
  const std::string prefix = "Bearer ";
  if (value.size() <= prefix.size() || value.compare(0, prefix.size(), prefix) != 0) return std::nullopt;
  const std::string token = value.substr(prefix.size());
  if (!storage::looks_like_api_token(token)) return std::nullopt;
  return store.storage->find_token(storage::hash_api_token(token));
}

bool App::lock_upload(storage::Id upload_id) {
  std::lock_guard lock(mutex_);
  return uploads_busy_.insert(upload_id).second;
}

void App::unlock_upload(storage::Id upload_id) {
  std::lock_guard lock(mutex_);
  uploads_busy_.erase(upload_id);
}

std::filesystem::path App::upload_part_path(storage::Id upload_id) const {
  return store.data_dir / "uploads" / (std::to_string(upload_id) + ".part");
}

std::shared_ptr<const Volume8> App::volume(const std::string& blob_hash) {
  {
    std::lock_guard lock(mutex_);
    for (const auto& [hash, v] : volumes_) {
      if (hash == blob_hash) return v;
    }
  }
  auto v = std::make_shared<const Volume8>(read_volume_mha(store.blobs->path_of(blob_hash)));
  std::lock_guard lock(mutex_);
  volumes_.insert(volumes_.begin(), {blob_hash, v});
  if (volumes_.size() > 2) volumes_.pop_back();
  return v;
}

nlohmann::json patient_to_json(const storage::Patient& p) {
  return {{"id", p.id}, {"external_id", p.external_id}, {"created_at", p.created_at}};
}

nlohmann::json visit_to_json(const storage::Visit& v) {
  return {{"id", v.id},
          {"patient_id", v.patient_id},
          {"visit_number", v.visit_number},
          {"label", v.label},
          {"scanned_at", v.scanned_at ? nlohmann::json(*v.scanned_at) : nlohmann::json(nullptr)},
          {"created_at", v.created_at}};
}

nlohmann::json session_to_json(const storage::SessionRecord& s) {
  nlohmann::json manifest = nlohmann::json::parse(s.manifest_json, nullptr, false);
  return {{"id", s.id},
          {"visit_id", s.visit_id},
          {"upload_id", s.upload_id ? nlohmann::json(*s.upload_id) : nlohmann::json(nullptr)},
          {"bundle_sha256", s.bundle_hash},
          {"bundle_size", s.bundle_size},
          {"frames", s.frames},
          {"manifest", manifest.is_discarded() ? nlohmann::json::object() : manifest},
          {"created_at", s.created_at}};
}

nlohmann::json upload_to_json(const storage::Upload& u, std::uint64_t offset) {
  nlohmann::json problems = nlohmann::json::array();
  if (u.problems_json) {
    problems = nlohmann::json::parse(*u.problems_json, nullptr, false);
    if (problems.is_discarded()) problems = nlohmann::json::array();
  }
  return {{"id", u.id},
          {"visit_id", u.visit_id},
          {"state", u.state},
          {"size", u.declared_size},
          {"sha256", u.declared_sha256},
          {"offset", offset},
          {"filename", u.filename},
          {"then_queue", u.then_queue ? nlohmann::json(*u.then_queue) : nlohmann::json(nullptr)},
          {"problems", problems},
          {"session_id", u.session_id ? nlohmann::json(*u.session_id) : nlohmann::json(nullptr)},
          {"created_at", u.created_at},
          {"updated_at", u.updated_at}};
}

nlohmann::json artifact_to_json(const storage::Artifact& a) {
  return {{"id", a.id},         {"job_id", a.job_id},         {"kind", a.kind},
          {"name", a.name},     {"media_type", a.media_type}, {"size", a.size},
          {"sha256", a.blob_hash}, {"created_at", a.created_at}};
}

StringResponse not_found(const std::string& what, storage::Id id) {
  return error_response(http::status::not_found, "not_found", "no " + what + " " + std::to_string(id));
}

}  // namespace skinmap::server
