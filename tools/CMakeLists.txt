add_subdirectory(skinmap)
