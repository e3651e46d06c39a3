# skinmap_warnings: an interface target every project target links to, so warning flags
# are stated once. Third-party headers are included as SYSTEM and stay quiet.
add_library(skinmap_warnings INTERFACE)
target_compile_options(skinmap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual)
if(SKINMAP_WERROR)
  target_compile_options(skinmap_warnings INTERFACE -Werror)
endif()
