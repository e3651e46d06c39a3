// Versioned schema migrations, applied in order at start inside one transaction each.
//
// The database records every applied version in schema_migrations. A database newer
// than this build (a version we do not know) is refused rather than used, and every
// migration applied is returned so the caller can say so: nothing changes silently.
#pragma once

#include <string>
#include <vector>

namespace skinmap::storage {

class Database;

struct Migration {
  int version = 0;
  std::string name;
  std::string sql;
};

// The schema's history, oldest first. Never edit an entry once released; append one.
const std::vector<Migration>& schema_migrations();

// Applies the migrations not yet in the database; returns those applied now. Throws
// StorageError when the database holds a version this build does not know.
std::vector<Migration> apply_migrations(Database& db);

int current_schema_version(Database& db);

}  // namespace skinmap::storage
