// Cross-visit lookups: the visit-to-visit transforms found by relocalization, per patient
// and per visit, each with the artifact of the session's poses in the first visit's frame.
#include "server/app.h"

namespace skinmap::server {

nlohmann::json visit_transform_to_json(const storage::VisitTransform& t) {
  return {{"id", t.id},
          {"from_visit_id", t.from_visit_id},
          {"to_visit_id", t.to_visit_id},
          {"job_id", t.job_id},
          {"transform", nlohmann::json::parse(t.transform_json, nullptr, false)},
          {"residual_mm", t.residual_mm ? nlohmann::json(*t.residual_mm) : nlohmann::json(nullptr)},
          {"created_at", t.created_at}};
}

namespace {

nlohmann::json with_poses_artifact(App& app, storage::Id clinic_id, const storage::VisitTransform& t) {
  nlohmann::json j = visit_transform_to_json(t);
  j["poses_artifact_id"] = nullptr;
  for (const storage::Artifact& a : app.store.storage->list_artifacts(clinic_id, t.job_id)) {
    if (a.name == "first_visit_poses.json") j["poses_artifact_id"] = a.id;
  }
  return j;
}

}  // namespace

void add_cross_visit_routes(App& app) {
  Router& r = app.router;
  r.add(http::verb::get, "/api/v1/patients/{patient_id}/visit-transforms", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("patient_id");
    if (!app.store.storage->get_patient(c.clinic_id, id)) return not_found("patient", id);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& t : app.store.storage->list_visit_transforms(c.clinic_id, id)) {
      out.push_back(with_poses_artifact(app, c.clinic_id, t));
    }
    return json_response(http::status::ok, {{"visit_transforms", out}});
  });
  r.add(http::verb::get, "/api/v1/visits/{visit_id}/visit-transforms", [&app](RequestContext& c) -> Response {
    const storage::Id id = c.ids.at("visit_id");
    const std::optional<storage::Visit> visit = app.store.storage->get_visit(c.clinic_id, id);
    if (!visit) return not_found("visit", id);
    nlohmann::json out = nlohmann::json::array();
    for (const auto& t : app.store.storage->list_visit_transforms(c.clinic_id, visit->patient_id)) {
      if (t.from_visit_id == id || t.to_visit_id == id) out.push_back(with_poses_artifact(app, c.clinic_id, t));
    }
    return json_response(http::status::ok, {{"visit_transforms", out}});
  });
}

}  // namespace skinmap::server
