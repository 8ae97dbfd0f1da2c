# server/: membrane-coordinator, the control plane (DESIGN.md, "Parts"). Depends on protocol/ only;
# nothing here includes peer/. One folder (and library target) per concern:
#   planner/  partition planning over the tile graph (pure, no I/O)
#   store/    SQLite persistence of sessions, geometry, peers, partitions and the event log
#   api/      the coordinator's state and handle(): the route table, one file per resource (no sockets)
#   http/     Boost.Beast: listener, HTTP and WebSocket connections, static files, signals
#   cli/      the membrane-coordinator command
add_subdirectory(planner)
add_subdirectory(store)
add_subdirectory(api)
add_subdirectory(http)
add_subdirectory(cli)
