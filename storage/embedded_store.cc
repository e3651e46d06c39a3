#include "storage/embedded_store.h"

namespace skinmap::storage {

EmbeddedStore open_embedded_store(const std::filesystem::path& data_dir) {
  std::filesystem::create_directories(data_dir / "uploads");
  EmbeddedStore store;
  store.data_dir = data_dir;
  store.connection = std::make_shared<SqliteConnection>(data_dir / "skinmap.db");
  store.storage = std::make_unique<SqliteStorage>(store.connection);
  store.jobs = std::make_unique<SqliteJobQueue>(store.connection);
  store.blobs = std::make_unique<BlobStore>(data_dir / "blobs");
  store.blobs->remove_stale_temporaries();
  return store;
}

}  // namespace skinmap::storage
