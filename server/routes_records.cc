// Health, metrics, patients, visits and sessions.
#include "server/app.h"
#include "storage/migrations.h"
#include "storage/sqlite_db.h"

namespace skinmap::server {
namespace {

std::string required_string(const nlohmann::json& body, const char* field, std::size_t max_length) {
  if (!body.contains(field) || !body[field].is_string()) {
    throw BadRequest{http::status::bad_request, "bad_field", std::string(field) + ": required string"};
  }
  const std::string value = body[field];
  if (value.empty() || value.size() > max_length) {
    throw BadRequest{http::status::bad_request, "bad_field",
                     std::string(field) + ": must be 1 to " + std::to_string(max_length) + " characters"};
  }
  return value;
}

std::optional<std::string> optional_string(const nlohmann::json& body, const char* field, std::size_t max_length) {
  if (!body.contains(field) || body[field].is_null()) return std::nullopt;
  if (!body[field].is_string() || body[field].get<std::string>().size() > max_length) {
    throw BadRequest{http::status::bad_request, "bad_field",
                     std::string(field) + ": must be a string of at most " + std::to_string(max_length) + " characters"};
  }
  return body[field].get<std::string>();
}

}  // namespace

void add_record_routes(App& app) {
  Router& r = app.router;

  Route& health = r.add(http::verb::get, "/api/v1/health", [&app](RequestContext&) -> Response {
    return json_response(http::status::ok, {{"status", app.shutting_down ? "stopping" : "ok"},
                                             {"version", "0.1.0"},
                                             {"schema_version", storage::schema_migrations().back().version}});
  });
  health.needs_token = false;

  r.add(http::verb::get, "/api/v1/metrics", [&app](RequestContext&) -> Response {
    StringResponse res{http::status::ok, 11};
    res.set(http::field::content_type, "text/plain; version=0.0.4");
    std::string text = app.metrics.render(app.store.jobs->counts_by_state());
    text += "# TYPE skinmap_jobs_running_here gauge\nskinmap_jobs_running_here " + std::to_string(app.jobs->running()) +
            "\n";
    text += "# TYPE skinmap_websocket_subscriptions gauge\nskinmap_websocket_subscriptions " +
            std::to_string(app.hub.subscriptions()) + "\n";
    res.body() = std::move(text);
    res.prepare_payload();
    return res;
  }).scope = "metrics";  // server-wide figures: an operator's token, not any clinic's

  // A ticket carries the token's clinic and scopes; it is spent by one WebSocket upgrade.
  r.add(http::verb::post, "/api/v1/ws-tickets", [&app](RequestContext& c) -> Response {
    const WsTicket t = app.ws_tickets.issue(storage::TokenGrant{c.clinic_id, c.scopes});
    StringResponse res = json_response(
        http::status::created,
        {{"ticket", t.ticket}, {"expires_at", t.expires_at}, {"ttl_s", app.options.ws_ticket_ttl_s}, {"url", "/api/v1/ws?ticket=" + t.ticket}});
    res.set(http::field::cache_control, "no-store");
    return res;
  });

  r.add(http::verb::get, "/api/v1/patients", [&app](RequestContext& c) -> Response {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& p : app.store.storage->list_patients(c.clinic_id)) list.push_back(patient_to_json(p));
    return json_response(http::status::ok, {{"patients", list}});
  });

  r.add(http::verb::post, "/api/v1/patients", [&app](RequestContext& c) -> Response {
    const nlohmann::json body = parse_json_object(c.body);
    const std::string external_id = required_string(body, "external_id", 200);
    try {
      return json_response(http::status::created, patient_to_json(app.store.storage->create_patient(c.clinic_id, external_id)));
    } catch (const storage::StorageError& e) {
      if (e.code() != storage::StorageError::Code::kConflict) throw;
      return error_response(http::status::conflict, "conflict", "this clinic already has patient " + external_id);
    }
  }).scope = "write";

  r.add(http::verb::get, "/api/v1/patients/{patient_id}", [&app](RequestContext& c) -> Response {
    const auto p = app.store.storage->get_patient(c.clinic_id, c.ids.at("patient_id"));
    if (!p) return not_found("patient", c.ids.at("patient_id"));
    return json_response(http::status::ok, patient_to_json(*p));
  });

  r.add(http::verb::get, "/api/v1/patients/{patient_id}/visits", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("patient_id");
    if (!app.store.storage->get_patient(c.clinic_id, id)) return not_found("patient", id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& v : app.store.storage->list_visits(c.clinic_id, id)) list.push_back(visit_to_json(v));
    return json_response(http::status::ok, {{"visits", list}});
  });

  r.add(http::verb::post, "/api/v1/patients/{patient_id}/visits", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("patient_id");
    const nlohmann::json body = parse_json_object(c.body);
    const std::string label = optional_string(body, "label", 200).value_or("");
    const auto scanned_at = optional_string(body, "scanned_at", 40);
    if (!app.store.storage->get_patient(c.clinic_id, id)) return not_found("patient", id);
    return json_response(http::status::created,
                         visit_to_json(app.store.storage->create_visit(c.clinic_id, id, label, scanned_at)));
  }).scope = "write";

  r.add(http::verb::get, "/api/v1/visits/{visit_id}", [&app](RequestContext& c) -> Response {
    const auto v = app.store.storage->get_visit(c.clinic_id, c.ids.at("visit_id"));
    if (!v) return not_found("visit", c.ids.at("visit_id"));
    return json_response(http::status::ok, visit_to_json(*v));
  });

  r.add(http::verb::get, "/api/v1/visits/{visit_id}/sessions", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("visit_id");
    if (!app.store.storage->get_visit(c.clinic_id, id)) return not_found("visit", id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& s : app.store.storage->list_sessions(c.clinic_id, id)) list.push_back(session_to_json(s));
    return json_response(http::status::ok, {{"sessions", list}});
  });

  r.add(http::verb::get, "/api/v1/sessions/{session_id}", [&app](RequestContext& c) -> Response {
    const auto s = app.store.storage->get_session(c.clinic_id, c.ids.at("session_id"));
    if (!s) return not_found("session", c.ids.at("session_id"));
    return json_response(http::status::ok, session_to_json(*s));
  });
}

}  // namespace skinmap::server
