# server/store: SQLite persistence of sessions, geometry, peers, partitions and the event log
# (see server/CMakeLists.txt). SQLite's C API directly, through Debian's libsqlite3-dev.
find_package(SQLite3 REQUIRED)

membrane_library(store
  SOURCES src/store.cpp
  PUBLIC_DEPS membrane::protocol
  PRIVATE_DEPS SQLite::SQLite3)
