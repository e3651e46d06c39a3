// Jobs: create, list, get, cancel, retry.
#include "server/app.h"
#include "storage/sqlite_db.h"

namespace skinmap::server {

void add_job_routes(App& app) {
  Router& r = app.router;

  r.add(http::verb::post, "/api/v1/jobs", [&app](RequestContext& c) -> Response {
    const nlohmann::json body = parse_json_object(c.body);
    if (!body.contains("session_id") || !body["session_id"].is_number_integer()) {
      throw BadRequest{http::status::bad_request, "bad_field", "session_id: required integer"};
    }
    const std::string kind_name = body.value("kind", std::string("reconstruct"));
    const JobKind* kind = app.jobs->kind(kind_name);
    if (kind == nullptr) {
      std::string known;
      for (const auto& n : app.jobs->kind_names()) known += (known.empty() ? "" : ", ") + n;
      throw BadRequest{http::status::bad_request, "bad_field", "kind: unknown job kind " + kind_name + " (this server runs " + known + ")"};
    }
    const nlohmann::json params = body.value("params", nlohmann::json::object());
    if (const std::string bad = kind->check_params(params); !bad.empty()) {
      throw BadRequest{http::status::bad_request, "bad_field", bad};
    }
    const storage::Id session_id = body["session_id"];
    try {
      const storage::Job job = app.store.jobs->enqueue(c.clinic_id, session_id, kind_name, params.dump());
      app.jobs->notify();
      return json_response(http::status::created, job_to_json(job));
    } catch (const storage::StorageError& e) {
      if (e.code() != storage::StorageError::Code::kNotFound) throw;
      return not_found("session", session_id);
    }
  }).scope = "write";

  r.add(http::verb::get, "/api/v1/jobs", [&app](RequestContext& c) -> Response {
    storage::JobFilter filter;
    if (auto it = c.query.find("session_id"); it != c.query.end()) {
      try {
        filter.session_id = std::stoll(it->second);
      } catch (...) {
        throw BadRequest{http::status::bad_request, "bad_query", "session_id: must be an integer"};
      }
    }
    if (auto it = c.query.find("state"); it != c.query.end()) {
      static const std::set<std::string> states = {"queued", "running", "succeeded", "failed", "cancelled"};
      if (!states.count(it->second)) {
        throw BadRequest{http::status::bad_request, "bad_query",
                         "state: must be queued, running, succeeded, failed or cancelled"};
      }
      filter.state = it->second;
    }
    nlohmann::json list = nlohmann::json::array();
    for (const auto& j : app.store.jobs->list(c.clinic_id, filter)) list.push_back(job_to_json(j));
    return json_response(http::status::ok, {{"jobs", list}});
  });

  r.add(http::verb::get, "/api/v1/jobs/{job_id}", [&app](RequestContext& c) -> Response {
    const auto j = app.store.jobs->get(c.clinic_id, c.ids.at("job_id"));
    if (!j) return not_found("job", c.ids.at("job_id"));
    return json_response(http::status::ok, job_to_json(*j));
  });

  r.add(http::verb::post, "/api/v1/jobs/{job_id}/cancel", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("job_id");
    const auto j = app.store.jobs->request_cancel(c.clinic_id, id);
    if (!j) return not_found("job", id);
    if (j->state == "running") app.jobs->cancel(id);
    app.hub.publish(id, {{"type", "job.state"}, {"job", job_to_json(*j)}});
    return json_response(http::status::accepted, job_to_json(*j));
  }).scope = "write";

  r.add(http::verb::post, "/api/v1/jobs/{job_id}/retry", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("job_id");
    try {
      const auto j = app.store.jobs->retry(c.clinic_id, id);
      if (!j) return not_found("job", id);
      app.jobs->notify();
      app.hub.publish(id, {{"type", "job.state"}, {"job", job_to_json(*j)}});
      return json_response(http::status::accepted, job_to_json(*j));
    } catch (const storage::StorageError& e) {
      if (e.code() != storage::StorageError::Code::kConflict) throw;
      return error_response(http::status::conflict, "conflict", e.what());
    }
  }).scope = "write";

  r.add(http::verb::get, "/api/v1/jobs/{job_id}/artifacts", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("job_id");
    if (!app.store.jobs->get(c.clinic_id, id)) return not_found("job", id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& a : app.store.storage->list_artifacts(c.clinic_id, id)) list.push_back(artifact_to_json(a));
    return json_response(http::status::ok, {{"artifacts", list}});
  });
}

}  // namespace skinmap::server
