skinmap_engine_library(skinmap_simulation
  SOURCES
    calibration_recordings.cc camera_renderer.cc mip_texture.cc phantom.cc scale_marker.cc
    probe_hairs.cc simulator.cc skin_texture.cc surface.cc trajectory.cc ultrasound_renderer.cc
  PUBLIC skinmap_io ${OpenCV_LIBS})
