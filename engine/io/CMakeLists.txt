skinmap_engine_library(skinmap_io
  SOURCES
    archive_extract.cc archive_write.cc bundle_limits.cc camera_frame_source.cc image_header.cc metaimage.cc video_frames.cc
    poses_file.cc report_file.cc session.cc session_bundle.cc session_parse.cc
    session_validate.cc session_write.cc
  PUBLIC skinmap_camera ${OpenCV_LIBS}
  PRIVATE LibArchive::LibArchive ZLIB::ZLIB)
