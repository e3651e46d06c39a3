skinmap_engine_library(skinmap_pipelines
  SOURCES reconstruction.cc relocalization.cc slam_report.cc
  PUBLIC skinmap_planar skinmap_slam skinmap_io skinmap_volume skinmap_fusion)
