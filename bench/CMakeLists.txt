# Benchmarks are never built by default (EXCLUDE_FROM_ALL) and never run as tests: bench/README.md.
add_subdirectory(sim)
add_subdirectory(runtime)
add_subdirectory(retrieval)
add_subdirectory(web)
