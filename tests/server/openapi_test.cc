// api/openapi.yaml documents exactly the routes the server registers, each with its
// responses, and every reference in it resolves; api/websocket.schema.json is sound.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>

#include "server/server.h"
#include "tests/server/yaml_json.h"
#include "tests/support/temp_dir.h"

namespace skinmap::testing {
namespace {

const std::filesystem::path kApiDir = SKINMAP_API_DIR;

nlohmann::json openapi() { return read_yaml_as_json(kApiDir / "openapi.yaml"); }

std::set<std::string> server_routes() {
  TempDir dir("skinmap-routes");
  server::ServerOptions options;
  options.data_dir = dir / "data";
  server::Server srv(options);
  std::set<std::string> routes = {"GET /api/v1/ws"};  // the upgrade is handled before routing
  for (const auto& r : srv.router().routes()) {
    routes.insert(std::string(boost::beast::http::to_string(r.method)) + " " + r.pattern);
  }
  return routes;
}

std::set<std::string> documented_routes(const nlohmann::json& doc) {
  std::set<std::string> routes;
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      routes.insert(upper + " " + path);
    }
  }
  return routes;
}

void collect_refs(const nlohmann::json& node, std::vector<std::string>& refs) {
  if (node.is_object()) {
    for (const auto& [k, v] : node.items()) {
      if (k == "$ref" && v.is_string()) refs.push_back(v);
      collect_refs(v, refs);
    }
  } else if (node.is_array()) {
    for (const auto& v : node) collect_refs(v, refs);
  }
}

const nlohmann::json* resolve(const nlohmann::json& doc, const std::string& ref) {
  if (ref.rfind("#/", 0) != 0) return nullptr;
  const nlohmann::json* node = &doc;
  std::size_t start = 2;
  while (start <= ref.size()) {
    std::size_t end = ref.find('/', start);
    if (end == std::string::npos) end = ref.size();
    const std::string key = ref.substr(start, end - start);
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
    start = end + 1;
  }
  return node;
}

TEST(OpenApi, IsVersion31AndDocumentsExactlyTheRegisteredRoutes) {
  const nlohmann::json doc = openapi();
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 4), "3.1.");
  const std::set<std::string> served = server_routes();
  const std::set<std::string> documented = documented_routes(doc);
  for (const auto& r : served) EXPECT_TRUE(documented.count(r)) << r << " is served but not in api/openapi.yaml";
  for (const auto& r : documented) EXPECT_TRUE(served.count(r)) << r << " is documented but not served";
  EXPECT_GE(served.size(), 20u);
}

TEST(OpenApi, EveryOperationListsItsResponsesAndEveryGuardedOneItsTokenRefusal) {
  const nlohmann::json doc = openapi();
  for (const auto& [path, item] : doc["paths"].items()) {
    std::set<std::string> declared_params;
    auto add_params = [&](const nlohmann::json& params) {
      for (const auto& p : params) {
        const nlohmann::json* resolved = p.contains("$ref") ? resolve(doc, p["$ref"]) : &p;
        ASSERT_NE(resolved, nullptr) << path;
        if ((*resolved)["in"] == "path") declared_params.insert((*resolved)["name"]);
      }
    };
    if (item.contains("parameters")) add_params(item["parameters"]);
    for (const auto& [method, op] : item.items()) {
      if (method == "parameters") continue;
      std::set<std::string> params = declared_params;
      if (op.contains("parameters")) {
        for (const auto& p : op["parameters"]) {
          const nlohmann::json* resolved = p.contains("$ref") ? resolve(doc, p["$ref"]) : &p;
          ASSERT_NE(resolved, nullptr);
          if ((*resolved)["in"] == "path") params.insert((*resolved)["name"]);
        }
      }
      const std::regex templ("\\{([a-z_]+)\\}");
      for (auto it = std::sregex_iterator(path.begin(), path.end(), templ); it != std::sregex_iterator(); ++it) {
        EXPECT_TRUE(params.count((*it)[1].str())) << method << " " << path << " does not declare " << (*it)[1];
      }
      ASSERT_TRUE(op.contains("responses") && !op["responses"].empty()) << method << " " << path;
      ASSERT_TRUE(op.contains("operationId")) << method << " " << path;
      const bool open = op.contains("security") && op["security"].empty();
      EXPECT_EQ(open, path == "/api/v1/health") << method << " " << path;
      if (!open) {
        EXPECT_TRUE(op["responses"].contains("401")) << method << " " << path << " lacks its 401";
      }
    }
  }
}

TEST(OpenApi, EveryReferenceResolves) {
  const nlohmann::json doc = openapi();
  std::vector<std::string> refs;
  collect_refs(doc, refs);
  EXPECT_GT(refs.size(), 50u);
  for (const auto& ref : refs) EXPECT_NE(resolve(doc, ref), nullptr) << ref;
}

TEST(WebSocketSchema, NamesEveryMessageTypeAndPointsIntoTheOpenApiDocument) {
  std::ifstream in(kApiDir / "websocket.schema.json");
  const nlohmann::json schema = nlohmann::json::parse(in);
  std::set<std::string> client, server_side;
  for (const auto& m : schema["$defs"]["client"]["oneOf"]) client.insert(m["properties"]["type"]["const"]);
  for (const auto& m : schema["$defs"]["server"]["oneOf"]) server_side.insert(m["properties"]["type"]["const"]);
  EXPECT_EQ(client, (std::set<std::string>{"subscribe", "unsubscribe", "ping"}));
  EXPECT_EQ(server_side,
            (std::set<std::string>{"hello", "subscribed", "unsubscribed", "job.progress", "job.state", "pong", "error"}));
  std::vector<std::string> refs;
  collect_refs(schema, refs);
  const nlohmann::json doc = openapi();
  for (const auto& ref : refs) {
    const std::size_t hash = ref.find('#');
    if (ref.compare(0, hash, "openapi.yaml") == 0) {
      EXPECT_NE(resolve(doc, ref.substr(hash)), nullptr) << ref;
    } else {
      EXPECT_NE(resolve(schema, ref.substr(hash)), nullptr) << ref;
    }
  }
}

}  // namespace
}  // namespace skinmap::testing
