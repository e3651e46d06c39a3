// A Beast body that sends bytes [offset, offset + length) of an open file, for
// downloads with HTTP Range. Beast's file_body always sends the whole file.
#pragma once

#include <boost/beast/core/file.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/optional.hpp>

#include <algorithm>
#include <cstdint>

namespace skinmap::server {

struct RangeFileBody {
  struct value_type {
    boost::beast::file file;
    std::uint64_t offset = 0;
    std::uint64_t length = 0;
  };

  static std::uint64_t size(const value_type& body) { return body.length; }

  class writer {
   public:
    using const_buffers_type = boost::asio::const_buffer;

    template <bool isRequest, class Fields>
    writer(boost::beast::http::header<isRequest, Fields>&, value_type& body) : body_(body), remain_(body.length) {}

    void init(boost::beast::error_code& ec) { body_.file.seek(body_.offset, ec); }

    boost::optional<std::pair<const_buffers_type, bool>> get(boost::beast::error_code& ec) {
      const std::size_t want = static_cast<std::size_t>(std::min<std::uint64_t>(remain_, sizeof buffer_));
      if (want == 0) {
        ec = {};
        return boost::none;
      }
      const std::size_t got = body_.file.read(buffer_, want, ec);
      if (ec) return boost::none;
      if (got == 0) {
        ec = boost::beast::http::error::short_read;
        return boost::none;
      }
      remain_ -= got;
      return {{const_buffers_type(buffer_, got), remain_ > 0}};
    }

   private:
    value_type& body_;
    std::uint64_t remain_;
    char buffer_[64 * 1024];
  };
};

}  // namespace skinmap::server
