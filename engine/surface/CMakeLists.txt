# Segmentation, surfaces (flying edges), mass properties, STL/VTP/VTI output.
# The only target that links VTK, privately: its headers expose no VTK type.
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel CommonExecutionModel FiltersCore IOGeometry IOXML)
skinmap_engine_library(skinmap_surface
  SOURCES segmentation.cc surface.cc
  PUBLIC skinmap_volume
  PRIVATE ${VTK_LIBRARIES})
