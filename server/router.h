// The route table: method + pattern ("/api/v1/patients/{patient_id}") -> handler.
// Path parameters named *_id must be positive integers, so no handler ever sees a
// raw path segment. The table is what the OpenAPI test compares api/openapi.yaml with.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "server/http_types.h"

namespace skinmap::server {

using Handler = std::function<Response(RequestContext&)>;
// Upload routes: checks the request before its body is read and returns the file to
// append the body to, or the response that refuses it.
struct UploadTarget {
  std::optional<Response> refusal;
  std::filesystem::path file;
  std::function<void()> release;  // called once the body has been handled (or failed)
};
using UploadPrepare = std::function<UploadTarget(RequestContext&)>;

enum class BodyKind { kJson, kUploadFile };

struct Route {
  http::verb method = http::verb::get;
  std::string pattern;
  Handler handler;
  bool needs_token = true;
  bool blocking = false;  // run on the blocking pool (hashing, validation, rendering)
  std::string scope = "read";  // scope the token must carry
  BodyKind body = BodyKind::kJson;
  UploadPrepare prepare;
  std::vector<std::string> segments;
};

struct RouteMatch {
  const Route* route = nullptr;
  bool path_known = false;  // some route has this path (405 rather than 404)
};

class Router {
 public:
  Route& add(http::verb method, std::string pattern, Handler handler);
  RouteMatch match(http::verb method, const std::string& path, std::map<std::string, storage::Id>& ids) const;
  const std::vector<Route>& routes() const { return routes_; }

 private:
  std::vector<Route> routes_;
};

std::vector<std::string> split_path(const std::string& path);

}  // namespace skinmap::server
