skinmap_test(skinmap_io_tests
  SOURCES
    archive_extract_test.cc image_header_test.cc metaimage_test.cc poses_file_test.cc
    report_file_test.cc sample_sessions_test.cc session_bundle_test.cc session_parse_test.cc
    session_video_test.cc session_write_test.cc
  LIBS skinmap_io ${OpenCV_LIBS})
