// The embedded defaults wired together under one data folder:
//   DIR/skinmap.db (SQLite, WAL), DIR/blobs/ (content-addressed), DIR/uploads/ (partial uploads)
#pragma once

#include <filesystem>
#include <memory>

#include "storage/blob_store.h"
#include "storage/sqlite_job_queue.h"
#include "storage/sqlite_storage.h"

namespace skinmap::storage {

struct EmbeddedStore {
  std::filesystem::path data_dir;
  std::shared_ptr<SqliteConnection> connection;
  std::unique_ptr<Storage> storage;
  std::unique_ptr<JobQueue> jobs;
  std::unique_ptr<BlobStore> blobs;

  const std::vector<Migration>& applied_migrations() const { return connection->applied_migrations(); }
};

// Creates the folder when needed, opens and migrates the database, removes temporaries
// a killed process left in the blob store.
EmbeddedStore open_embedded_store(const std::filesystem::path& data_dir);

}  // namespace skinmap::storage
