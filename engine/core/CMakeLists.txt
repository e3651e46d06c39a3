skinmap_engine_library(skinmap_core
  SOURCES error.cc file_util.cc format.cc json_fields.cc log.cc problems.cc progress.cc
  PUBLIC nlohmann_json::nlohmann_json Threads::Threads)
