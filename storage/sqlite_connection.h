// The one SQLite connection of the embedded store, opened with the pragmas the store
// relies on and migrated to the current schema. Shared by SqliteStorage and
// SqliteJobQueue; every use holds the mutex (statements are short).
//
// Pragmas: journal_mode=WAL (readers never block the writer; a crash leaves a WAL
// that SQLite replays), foreign_keys=ON (per connection in SQLite), and
// synchronous=FULL: every commit fsyncs the WAL, so a response the client has seen
// (an accepted upload, a queued job) survives even a power cut. NORMAL would also keep
// the file uncorrupted but may forget the last commits after power loss; our writes
// are few (metadata and throttled progress), so the fsync per commit is cheap.
#pragma once

#include <filesystem>
#include <mutex>
#include <vector>

#include "storage/migrations.h"
#include "storage/sqlite_db.h"

namespace skinmap::storage {

class SqliteConnection {
 public:
  explicit SqliteConnection(const std::filesystem::path& path);

  const std::vector<Migration>& applied_migrations() const { return applied_; }
  std::mutex& mutex() { return mutex_; }
  Database& db() { return db_; }

 private:
  Database db_;
  std::mutex mutex_;
  std::vector<Migration> applied_;
};

}  // namespace skinmap::storage
