// The last step of an upload: checksum, full validation with the session reader, then
// the bundle becomes a blob and a session (and, when asked, a queued job).
#pragma once

#include "server/app.h"

namespace skinmap::server {

// Where an upload's bytes are now: the .part file while receiving, or the blob when a
// process was killed between moving the bytes into the store and recording the session.
std::filesystem::path upload_bytes_path(App& app, const storage::Upload& upload);
std::uint64_t upload_offset(App& app, const storage::Upload& upload);

// 201 with the session, or 422 with every problem (the upload is then rejected).
Response finalize_upload(App& app, const storage::Upload& upload);

}  // namespace skinmap::server
