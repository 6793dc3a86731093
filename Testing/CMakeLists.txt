# Unit and integration tests (ctest). Benchmarks live in Benchmarks/ and are not tests.
add_subdirectory(Cxx)
