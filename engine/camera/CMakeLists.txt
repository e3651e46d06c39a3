skinmap_engine_library(skinmap_camera
  SOURCES camera_model.cc
  PUBLIC skinmap_geometry)
