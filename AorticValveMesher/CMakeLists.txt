# The module: command-line tools (and, later, the viewer and its plugin loader).
add_subdirectory(Cli)
add_subdirectory(Viewer)
