skinmap_engine_library(skinmap_pipelines
  SOURCES reconstruction.cc
  PUBLIC skinmap_planar skinmap_io skinmap_volume)
