skinmap_engine_library(skinmap_planar
  SOURCES planar_tracker.cc
  PUBLIC skinmap_features skinmap_estimators skinmap_io)
