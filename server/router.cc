#include "server/router.h"

#include <cerrno>
#include <cstdlib>

namespace skinmap::server {
namespace {

bool parse_id(const std::string& text, storage::Id& out) {
  if (text.empty() || text.size() > 18) return false;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
  }
  out = std::strtoll(text.c_str(), nullptr, 10);
  return out > 0;
}

}  // namespace

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t start = 1;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    parts.push_back(path.substr(start, end - start));
    start = end + 1;
  }
  return parts;
}

Route& Router::add(http::verb method, std::string pattern, Handler handler) {
  Route route;
  route.method = method;
  route.segments = split_path(pattern);
  route.pattern = std::move(pattern);
  route.handler = std::move(handler);
  routes_.push_back(std::move(route));
  return routes_.back();
}

RouteMatch Router::match(http::verb method, const std::string& path, std::map<std::string, storage::Id>& ids) const {
  RouteMatch result;
  if (path.empty() || path[0] != '/') return result;
  const std::vector<std::string> parts = split_path(path);
  for (const Route& route : routes_) {
    if (route.segments.size() != parts.size()) continue;
    std::map<std::string, storage::Id> found;
    bool ok = true;
    for (std::size_t i = 0; i < parts.size() && ok; ++i) {
      const std::string& seg = route.segments[i];
      if (seg.size() > 2 && seg.front() == '{' && seg.back() == '}') {
        storage::Id id = 0;
        ok = parse_id(parts[i], id);
        found[seg.substr(1, seg.size() - 2)] = id;
      } else {
        ok = seg == parts[i];
      }
    }
    if (!ok) continue;
    result.path_known = true;
    if (route.method == method) {
      result.route = &route;
      ids = std::move(found);
      return result;
    }
  }
  return result;
}

}  // namespace skinmap::server
