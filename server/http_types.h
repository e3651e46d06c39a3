// What handlers see and return: the request's parts already checked by the session
// (route matched, token valid, body within its limit) and a response variant.
#pragma once

#include <boost/beast/http.hpp>

#include <filesystem>
#include <map>
#include <string>
#include <variant>

#include <nlohmann/json.hpp>

#include "server/range_file_body.h"
#include "storage/records.h"

namespace skinmap::server {

namespace http = boost::beast::http;

using StringResponse = http::response<http::string_body>;
using FileResponse = http::response<RangeFileBody>;
using Response = std::variant<StringResponse, FileResponse>;

struct RequestContext {
  http::verb method = http::verb::get;
  std::string path;                           // without the query
  std::map<std::string, std::string> query;   // decoded
  std::map<std::string, storage::Id> ids;     // path parameters, e.g. "patient_id"
  http::fields headers;
  std::string body;                           // JSON routes
  std::filesystem::path body_file;            // upload routes: where the body was appended
  std::uint64_t body_bytes = 0;               // upload routes: bytes appended by this request
  storage::Id clinic_id = 0;
  std::string scopes;
};

StringResponse json_response(http::status status, const nlohmann::json& body);
// {"error": CODE, "message": MESSAGE} plus `extra` fields (e.g. "problems").
StringResponse error_response(http::status status, const std::string& code, const std::string& message,
                              const nlohmann::json& extra = nlohmann::json::object());
int status_code(const Response& response);

// The request body parsed as a JSON object; throws BadRequest naming the problem.
nlohmann::json parse_json_object(const std::string& body);

// Thrown by handlers for a client mistake; the session answers 400 (or `status`).
struct BadRequest {
  http::status status = http::status::bad_request;
  std::string code = "bad_request";
  std::string message;
};

// Percent-decoding of a query component ('+' is a space); false for a broken escape.
bool percent_decode(const std::string& in, std::string& out);
// Splits "a=1&b=2"; false when an escape is broken.
bool parse_query(const std::string& text, std::map<std::string, std::string>& out);

}  // namespace skinmap::server
