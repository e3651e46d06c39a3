# Freehand 3D compounding, hole filling, reslicing, PLUS sequences and configs.
# No VTK here: surfaces and .vti live in engine/surface.
skinmap_engine_library(skinmap_volume
  SOURCES
    clip_mask.cc compounder.cc hole_filling.cc output_extent.cc packed_runs.cc pixel_count_bound.cc plus_config.cc plus_frame_source.cc stick_fill.cc
    leave_out.cc plus_sequence.cc reconstruct.cc reslice.cc reconstruction_options.cc scene_frame_source.cc session_frame_source.cc volume_grid.cc
    volume_writers.cc
  PUBLIC skinmap_io skinmap_geometry skinmap_simulation Threads::Threads ${OpenCV_LIBS})
