# The HTTP/WebSocket service: wires the engine (pipelines, io, volume) and storage.
add_library(skinmap_server STATIC
  app.cc cross_visit.cc event_hub.cc http_session.cc http_types.cc job_kinds.cc job_runner.cc metrics.cc rate_limiter.cc
  router.cc routes_artifacts.cc routes_cross_visit.cc routes_jobs.cc routes_realignment.cc routes_records.cc routes_uploads.cc server.cc server_options.cc
  skin_map_records.cc upload_finalize.cc visit_alignment.cc volume_reframe.cc ws_session.cc ws_tickets.cc)
target_include_directories(skinmap_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(skinmap_server
  PUBLIC skinmap_storage skinmap_pipelines skinmap_slam skinmap_volume skinmap_io skinmap_core Boost::headers Threads::Threads
  PRIVATE skinmap_warnings)
