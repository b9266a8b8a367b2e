# What `cmake --install` puts where, and the Debian package (CPack).
install(TARGETS cubism RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY presets/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cubism/presets FILES_MATCHING PATTERN "*.toml")
