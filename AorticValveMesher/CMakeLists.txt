# The module: command-line tools (Cli/) and the viewer that loads the logic module at run time (Viewer/).
add_subdirectory(Cli)
if(AVM_BUILD_VIEWER)
  add_subdirectory(Viewer)
endif()
