#include "server/http_types.h"

namespace skinmap::server {

StringResponse json_response(http::status status, const nlohmann::json& body) {
  StringResponse res{status, 11};
  res.set(http::field::content_type, "application/json");
  res.body() = body.dump();
  res.prepare_payload();
  return res;
}

StringResponse error_response(http::status status, const std::string& code, const std::string& message,
                              const nlohmann::json& extra) {
  nlohmann::json body = {{"error", code}, {"message", message}};
  for (const auto& [k, v] : extra.items()) body[k] = v;
  return json_response(status, body);
}

int status_code(const Response& response) {
  return std::visit([](const auto& r) { return static_cast<int>(r.result_int()); }, response);
}

nlohmann::json parse_json_object(const std::string& body) {
  nlohmann::json j = nlohmann::json::parse(body.empty() ? "{}" : body, nullptr, false);
  if (j.is_discarded()) throw BadRequest{http::status::bad_request, "bad_json", "the request body is not valid JSON"};
  if (!j.is_object()) throw BadRequest{http::status::bad_request, "bad_json", "the request body must be a JSON object"};
  return j;
}

bool percent_decode(const std::string& in, std::string& out) {
  out.clear();
  for (std::size_t i = 0; i < in.size(); ++i) {
    const char c = in[i];
    if (c == '+') {
      out.push_back(' ');
    } else if (c == '%') {
      if (i + 2 >= in.size()) return false;
      auto hex = [](char h) -> int {
        if (h >= '0' && h <= '9') return h - '0';
        if (h >= 'a' && h <= 'f') return h - 'a' + 10;
        if (h >= 'A' && h <= 'F') return h - 'A' + 10;
        return -1;
      };
      const int hi = hex(in[i + 1]);
      const int lo = hex(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      out.push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else {
      out.push_back(c);
    }
  }
  return true;
}

bool parse_query(const std::string& text, std::map<std::string, std::string>& out) {
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('&', start);
    if (end == std::string::npos) end = text.size();
    const std::string pair = text.substr(start, end - start);
    if (!pair.empty()) {
      const std::size_t eq = pair.find('=');
      std::string key, value;
      if (!percent_decode(pair.substr(0, eq), key)) return false;
      if (eq != std::string::npos && !percent_decode(pair.substr(eq + 1), value)) return false;
      out[key] = value;
    }
    start = end + 1;
  }
  return true;
}

}  // namespace skinmap::server
