# Persistence: SQLite metadata and the content-addressed blob store. No vision code.
add_library(skinmap_storage STATIC
  api_token.cc blob_store.cc embedded_store.cc migrations.cc sha256.cc sqlite_connection.cc sqlite_db.cc
  sqlite_job_queue.cc sqlite_storage.cc)
target_include_directories(skinmap_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skinmap_storage PUBLIC SQLite::SQLite3 OpenSSL::Crypto PRIVATE skinmap_warnings)
