#include "storage/sqlite_connection.h"

namespace skinmap::storage {

SqliteConnection::SqliteConnection(const std::filesystem::path& path) : db_(path) {
  db_.exec("PRAGMA journal_mode=WAL");
  db_.exec("PRAGMA synchronous=FULL");
  db_.exec("PRAGMA foreign_keys=ON");
  Statement fk = db_.prepare("PRAGMA foreign_keys");
  if (!fk.step() || fk.int64(0) != 1) {
    throw StorageError(StorageError::Code::kFailed, "SQLite: foreign keys could not be turned on");
  }
  applied_ = apply_migrations(db_);
}

}  // namespace skinmap::storage
