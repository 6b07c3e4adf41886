# Writes version.h with the checkout's current revision; run at every build (cmake -P), not only
# when CMake configures, so that `atu --version` and the manifests of `atu animate` name the
# commit that was built. configure_file rewrites the header only when its text changes, so a
# build at the same revision recompiles nothing.
# Arguments: -DATU_SOURCE_DIR= -DPROJECT_VERSION= -DATU_VERSION_INPUT= -DATU_VERSION_OUTPUT=
execute_process(COMMAND git describe --always --dirty --abbrev=10
  WORKING_DIRECTORY ${ATU_SOURCE_DIR} OUTPUT_VARIABLE ATU_GIT_REVISION
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT ATU_GIT_REVISION)
  set(ATU_GIT_REVISION "unknown")
endif()
configure_file(${ATU_VERSION_INPUT} ${ATU_VERSION_OUTPUT} @ONLY)
