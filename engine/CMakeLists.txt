# The engine: vision and imaging, with no knowledge of HTTP or SQL.
# One target per folder; a folder may use only the folders above it in this list.
function(skinmap_engine_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC} PRIVATE skinmap_warnings ${ARG_PRIVATE})
endfunction()

add_subdirectory(core)      # errors, logging, progress/cancel, JSON helpers, files
add_subdirectory(geometry)  # rigid and similarity transforms, rotations
add_subdirectory(camera)    # pinhole camera with OpenCV distortion
add_subdirectory(io)        # session bundles, output files, MetaImage
add_subdirectory(estimators)  # RANSAC homography and relative pose, pose from homography
add_subdirectory(features)  # grey conversion, CLAHE, SIFT, descriptor matching
add_subdirectory(calibration)  # camera intrinsics from checkerboards
add_subdirectory(planar)    # planar skin tracking by chained homographies (thesis 2.1)
add_subdirectory(slam)      # skin SLAM: mapping, tracking, relocalization, loop closure (thesis 2.2, 2.4)
add_subdirectory(simulation)  # synthetic scan sessions with ground truth (skinmap simulate)
add_subdirectory(volume)      # freehand 3D compounding, reslicing, PLUS sequences (no VTK)
add_subdirectory(surface)     # segmentation, surfaces, volume/area, STL/VTP/VTI (the only VTK user)
add_subdirectory(fusion)      # Bayesian pose fusion of camera, ultrasound and motion prior (thesis 2.3)
add_subdirectory(pipelines)  # whole reconstructions: session in, spec outputs out
