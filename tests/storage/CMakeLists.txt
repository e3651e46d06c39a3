skinmap_test(skinmap_storage_tests
  SOURCES blob_store_test.cc sqlite_storage_test.cc sqlite_job_queue_test.cc
  LIBS skinmap_storage)
