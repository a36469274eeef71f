# Checks of the source tree itself (docs/architecture.md's module table against the CMake
# files and the includes); reads files under HANDPOSE_SOURCE_DIR, links no module but core.
handpose_glob_tests(architecture DEPS handpose::core)
