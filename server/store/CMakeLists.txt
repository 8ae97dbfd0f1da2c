# server/store: persistence of sessions, peers, partitions and the event log (SQLite) and of
# geometry (one file a session, outside the database's write lock)
# (see server/CMakeLists.txt). SQLite's C API directly, through Debian's libsqlite3-dev.
find_package(SQLite3 REQUIRED)

membrane_library(store
  SOURCES src/store.cpp src/geometry_files.cpp
  PUBLIC_DEPS membrane::protocol
  PRIVATE_DEPS SQLite::SQLite3)
