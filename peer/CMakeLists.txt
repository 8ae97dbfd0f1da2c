# peer/: everything that computes. One folder (and library target) per concern.
add_subdirectory(geometry)
