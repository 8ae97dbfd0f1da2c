# server/store: the coordinator's SQLite store against real files. The test reads counts and
# pragmas back through SQLite's C API itself, independently of the Store.
find_package(SQLite3 REQUIRED)

membrane_test(store_test
  SOURCES store_test.cpp
  LIBS membrane::store SQLite::SQLite3
  LABELS unit)
