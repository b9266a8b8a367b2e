# What `cmake --install` puts where, and the Debian package (CPack).
#
#   PREFIX/bin/cubism
#   PREFIX/share/cubism/recordings/   the bundled clips (*.mp4) and shard sets (*.json)
#   PREFIX/share/cubism/presets/      the shipped presets
#   PREFIX/share/doc/cubism/          README.md and docs/ (the guide, the formats, their images, the examples)
#   PREFIX/share/man/man1/cubism.1    the man page (docs/cubism.1)
#   PREFIX/share/bash-completion/completions/cubism, PREFIX/share/zsh/vendor-completions/_cubism
#   PREFIX/lib/systemd/system/cubism.service  (docs/cubism.service, ExecStart at PREFIX/bin/cubism)
#
# The program finds its data relative to itself (live/data_paths.hpp), so an
# installed prefix can be moved.
include(GNUInstallDirs)

# The shipped data's search (live/data_paths.cpp): the install layout's path
# from the program's folder to share/cubism, and the build and source trees
# (read only by a program that lies in the build tree).
file(RELATIVE_PATH CUBISM_DATA_RELATIVE "${CMAKE_INSTALL_FULL_BINDIR}" "${CMAKE_INSTALL_FULL_DATADIR}/cubism")
set_property(SOURCE live/data_paths.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  CUBISM_DATA_RELATIVE="${CUBISM_DATA_RELATIVE}" CUBISM_BUILD_TREE="${CMAKE_BINARY_DIR}"
  CUBISM_SOURCE_TREE="${CMAKE_SOURCE_DIR}")

set(CUBISM_DATA_DESTINATION ${CMAKE_INSTALL_DATADIR}/cubism)
set(CUBISM_DOC_DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/cubism)

install(TARGETS cubism RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY recordings/ DESTINATION ${CUBISM_DATA_DESTINATION}/recordings
        FILES_MATCHING PATTERN "*.mp4" PATTERN "*.json")
install(DIRECTORY presets/ DESTINATION ${CUBISM_DATA_DESTINATION}/presets FILES_MATCHING PATTERN "*.toml")

# The docs as the repository lays them out (README.md beside docs/), so that
# their links between each other and to their images hold.
install(FILES README.md DESTINATION ${CUBISM_DOC_DESTINATION})
file(GLOB CUBISM_DOC_PAGES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/docs/*.md ${CMAKE_SOURCE_DIR}/docs/*.toml)
install(FILES ${CUBISM_DOC_PAGES} docs/cubism.service DESTINATION ${CUBISM_DOC_DESTINATION}/docs)
install(DIRECTORY docs/images docs/presets DESTINATION ${CUBISM_DOC_DESTINATION}/docs)
install(FILES docs/cubism.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)

# At install time, with the prefix being installed to:
# - the systemd unit, its ExecStart (and its comments) naming PREFIX/bin/cubism;
# - the shell completions, their lists (commands, options, styles, parameters)
#   read from the program just built (packaging/completions/generate.cmake), so
#   they follow what the program takes.
install(CODE "
  set(cubism_program \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/cubism\")
  file(READ \"${CMAKE_SOURCE_DIR}/docs/cubism.service\" cubism_unit)
  string(REPLACE \"/usr/local/bin/cubism\" \"\${cubism_program}\" cubism_unit \"\${cubism_unit}\")
  file(MAKE_DIRECTORY \"${CMAKE_BINARY_DIR}/packaging\")
  string(RANDOM LENGTH 8 cubism_nonce)
  set(cubism_staged \"${CMAKE_BINARY_DIR}/packaging/unit-\${cubism_nonce}\")
  file(WRITE \"\${cubism_staged}/cubism.service\" \"\${cubism_unit}\")
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/lib/systemd/system\" TYPE FILE FILES \"\${cubism_staged}/cubism.service\")
  file(REMOVE_RECURSE \"\${cubism_staged}\")
  execute_process(COMMAND \"${CMAKE_COMMAND}\" -DCUBISM=$<TARGET_FILE:cubism>
                          -DTEMPLATES=${CMAKE_SOURCE_DIR}/packaging/completions -DOUTPUT=${CMAKE_BINARY_DIR}/completions
                          -P ${CMAKE_SOURCE_DIR}/packaging/completions/generate.cmake
                  RESULT_VARIABLE cubism_generated)
  if(NOT cubism_generated EQUAL 0)
    message(FATAL_ERROR \"the shell completions could not be generated from $<TARGET_FILE:cubism>\")
  endif()
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/bash-completion/completions\"
       TYPE FILE FILES \"${CMAKE_BINARY_DIR}/completions/cubism\")
  file(INSTALL DESTINATION \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/zsh/vendor-completions\"
       TYPE FILE FILES \"${CMAKE_BINARY_DIR}/completions/_cubism\")
")

# The Debian package: `make deb`, or `cpack -G DEB` in the build folder.
# Its dependencies are the shared libraries the program links (dpkg-shlibdeps),
# so the runtime libraries only, never their -dev packages.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME cubism)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "Cubism")
set(CPACK_PACKAGE_CONTACT "Cubism maintainers <cubism@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "live video instrument: Cubist styles sliced from a space-time video cube")
set(CPACK_PACKAGE_DESCRIPTION
    "Frames from a camera or a file enter a sliding space-time video cube; styles (a Hockney mosaic, \
impressionist strokes, Voronoi diamonds, Mondrian cells, shards, Futurist time slices) grow stroke-solids \
inside it, and every output frame is a slice of them, drawn with OpenGL. Played live with MIDI, OSC, HID \
and the keyboard, rendered headless to MP4, or run unattended as an installation under systemd.")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${CPACK_PACKAGE_CONTACT}")
set(CPACK_DEBIAN_PACKAGE_SECTION video)
# The linked libraries come from dpkg-shlibdeps; the Mesa driver (llvmpipe
# where there is no GPU) is loaded by EGL at run time, so it is named here.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libgl1-mesa-dri")
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
include(CPack)
