skinmap_engine_library(skinmap_geometry
  SOURCES rigid3.cc rotation.cc sim3.cc trajectory_error.cc
  PUBLIC skinmap_core Eigen3::Eigen)
