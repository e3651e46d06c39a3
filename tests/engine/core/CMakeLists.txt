skinmap_test(skinmap_core_tests
  SOURCES error_test.cc file_util_test.cc json_fields_test.cc log_test.cc progress_test.cc
  LIBS skinmap_core)
